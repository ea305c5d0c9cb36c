"""Simulation stage: plants, references, disturbances and the multirate loop.

Imports config, control and the stages below them.
"""
