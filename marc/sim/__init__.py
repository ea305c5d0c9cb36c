"""Simulation stage: plants, references, disturbances and the multirate loop."""
