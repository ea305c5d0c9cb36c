name: json_log
duration: 0.04
seed: 3
plant: {kind: bench, coulomb: 0.006}
controllers:
  - {name: PID, kind: pid}
  - {name: IIa, kind: marc, algorithm: 2, adaptive: true, friction: true}
  - {name: Mine, kind: python, entry: "my_ctrl.py:Pd"}
