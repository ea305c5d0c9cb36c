"""Run stage: a scenario run into a run folder (every controller, every variant), the
comparison of bench and ideal plant, and the size limits of a run.
"""
