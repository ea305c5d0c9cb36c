"""Analysis stage: metrics, expectations and linear models of the loop.

Metric sinks publish and never change what they receive; imports results and below.
"""
