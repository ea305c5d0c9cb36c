"""What config and control agree on, below both: the controller kinds (their
parameters, their class and their timing needs) and the rates (periods as integer ticks).

Imports only :mod:`marc.typed`.
"""
