# How adaptive Algorithm I degrades as friction, inertia mismatch and coupling stiffness vary,
# over 5 noise seeds: 4 friction levels x 5 inertias x 2 random stiffness samples x 5 seeds =
# 200 points, PID and I-adaptive at each, 2 s each on the MuJoCo bench with encoder noise.
#   marc sweep sweeps/degradation.yaml            (every core)
#   marc sweep sweeps/degradation.yaml --dask local --workers 2
name: degradation
description: Adaptive Algorithm I against PID as friction, true inertia and coupling stiffness vary.
base: ../scenarios/table3_bench.yaml
set:
  duration: 2.0
  plant.encoder.noise: 2e-5
controllers: [PID, I-adaptive]
axes:
  plant.coulomb: [0.0, 0.01, 0.02, 0.03]
  plant.J: {start: 20e-4, stop: 80e-4, num: 5}
random:
  samples: 2
  seed: 7
  ranges: {plant.coupling.stiffness: [400, 1600]}
seeds: 5
metric: rmsd
