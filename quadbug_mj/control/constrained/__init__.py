"""control.constrained"""
