"""The ``quadbug`` command line: thin modules over the library, one per command.

Owns: argument parsing, the checks of output folders, progress bars, Ctrl-C, exit
statuses and the text the commands print. May import every layer below it; no
library module imports it.

* :mod:`.fly`, :mod:`.paper`, :mod:`.listing` (``list``), :mod:`.generate`,
  :mod:`.truth`, :mod:`.sweep`, :mod:`.report`: one command each (``add_parser(sub)``, ``run(args)``);
* :mod:`.args`, :mod:`.mesh_args`, :mod:`.disturbance_args`: the shared argument
  groups, and the mission the arguments describe;
* :mod:`.to_folder`: one flight's outputs in a folder (``fly`` and ``paper``);
* :mod:`.common`: exit statuses, usage errors, folders, progress, Ctrl-C.

mujoco and the flight stack are imported inside :func:`main`, after
:func:`quadbug_mj.outputs.gl_backend.configure_gl_backend` has chosen MuJoCo's OpenGL
backend (MuJoCo reads ``MUJOCO_GL`` once, at import): the command modules import the
library only inside their functions.

Exit statuses: 0 reached (and every output written), 1 the flight ended otherwise
(sweep: some flights ended in error), 2 bad arguments, an unusable map or folder, or
no OpenGL for a video (nothing written), 3 an output is incomplete, 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import Sequence

from quadbug_mj.cli import fly, generate, listing, paper, report, sweep, truth
from quadbug_mj.cli.common import (EXIT_INCOMPLETE, EXIT_INTERRUPTED, EXIT_NOT_REACHED, EXIT_REACHED,
                                   EXIT_USAGE, SIGINT_FLAGS, Parser, SigintFlag, UsageError, one_line,
                                   package_version)
from quadbug_mj.errors import PlannerError, RenderError
from quadbug_mj.outputs.gl_backend import configure_gl_backend, import_mujoco

__all__ = ["main", "build_parser", "UsageError", "EXIT_REACHED", "EXIT_NOT_REACHED", "EXIT_USAGE",
           "EXIT_INCOMPLETE", "EXIT_INTERRUPTED"]

#: The commands, in the order 'quadbug --help' lists them.
COMMANDS = (fly, paper, listing, generate, truth, sweep, report)

_DESCRIPTION = """\
Quadrotor obstacle avoidance in MuJoCo: 32 infrared rangefinders feed Bug2 or
online-Bug2, and re-linearised predictive functional control (PFC) flies the
path, as in "Path Planning and Tracking for a Quadrotor with the Aim of Obstacle
Avoidance Using the BUG2 and Predictive Control" (see README.md). A flight is
simulated in about a second; its video takes five to fifteen seconds more (--jobs).
"""

_EPILOG = """\
examples:
  quadbug list                                  the built-in maps
  quadbug fly paper-2                           Bug2 on scenario 2, video + figures in renders/paper-2-bug2/
  quadbug fly paper-2 --planner online-bug2 --no-video
  quadbug fly my_map.xml --start 1 1 5 --goal 9 9 5 --sensor-range 0.4
  quadbug paper --no-video                      all six flights of the paper and Tables 2-3
  quadbug fly paper-2 --wind 4 --turbulence light --ir-noise 0.01 --ir-dropout 0.02 --gps-noise 0.02 --seed 3
  quadbug fly paper-2 --disturbances scenarios/disturbances.toml --rotor-fault 1 0.7 9
  quadbug fly paper-2 --planner examples.potential_field:PotentialFieldPlanner --planner-param repulsion=0.6
                                                your own planner class (quadbug_mj.planning.protocol)
  quadbug generate city --seed 3 --out city3.xml  a generated map, and whether its goal is reachable
  quadbug sweep --maps gen:boxes gen:city --seeds 0-99 --sensor-range 0.3 0.4 --out renders/sweep
                                                a campaign: runs.csv, summary.md, plots (see 'sweep --help')
  quadbug report renders/sweep-a renders/sweep-b --out renders/merged
                                                one report of two campaign folders

exit status: 0 reached (and every output written), 1 the flight ended otherwise,
2 bad arguments / unusable map / unwritable or busy folder / no OpenGL / a plug-in
planner that failed (nothing written),
3 an output is incomplete (e.g. the video encoder failed), 130 interrupted (Ctrl-C:
the run's partial outputs are removed).

A map's physics options that would change what a flight means (<flag>, gravity,
wind, integrator, <size memory>, obstacle collision bits and margins) are replaced
by the project's, each with a notice on stderr.
"""



def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="quadbug", description=_DESCRIPTION, epilog=_EPILOG,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"quadbug_mj {package_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``quadbug`` command line; returns the exit status (module doc)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(f"quadbug: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE  # pragma: no mutate (--help and --version exit with 0 or None: 'or' and 'and' give 0 alike)
    configure_gl_backend(rendering=not args.no_video)  # every command sets no_video (build_parser)
    flag = SigintFlag()
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, flag)
    SIGINT_FLAGS.append(flag)
    try:
        import_mujoco()
        return args.func(args)
    except UsageError as exc:
        print(f"quadbug {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except RenderError as exc:
        print(f"quadbug {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except PlannerError as exc:  # a plug-in planner failed mid-flight (its outputs were removed)
        print(f"quadbug {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"quadbug {args.command}: interrupted; the partial outputs of this run were removed",
              file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. 'quadbug list | head': stop quietly (Python docs' recipe)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    finally:
        SIGINT_FLAGS.remove(flag)
        if previous is not None:
            signal.signal(signal.SIGINT, previous)



