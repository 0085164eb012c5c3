"""The package version (layer 0: imports nothing); ``quadbug_mj.__version__`` re-exports it."""

__version__ = "0.1.0"
