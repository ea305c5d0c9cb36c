"""Analysis stage: metrics, expectations and linear models of the loop."""
