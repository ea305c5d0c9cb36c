# How adaptive Algorithm I degrades as friction, inertia mismatch and coupling stiffness vary,
# over 5 noise seeds: 4 friction levels x 5 inertias x 2 random stiffness samples x 5 seeds =
# 200 points, PID and I-adaptive at each, 2 s each on the MuJoCo bench with encoder noise.
#   marc sweep sweeps/degradation.yaml            (every core)
#   marc sweep sweeps/degradation.yaml --dask local --workers 2
# The base's two sides are equal, so its coupling carries no torque and a stiffness axis would
# measure nothing (issue 20: two stiffness samples gave the same RMSD to 6e-14). The set gives
# the sides paper_hardware.yaml's split (45 % of J, D, U and friction on the encoder side) and
# torque gains (1.02, 0.98), so the coupling twists and its stiffness is a real axis.
name: degradation
description: Adaptive Algorithm I against PID as friction, true inertia and coupling stiffness vary.
base: ../scenarios/table3_bench.yaml
set:
  duration: 2.0
  plant.encoder.noise: 2e-5
  plant.motor1_share: 0.45
  plant.side1.torque_gain: 1.02
  plant.side2.torque_gain: 0.98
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
