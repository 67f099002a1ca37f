# Beyond the papers: how much of what the controllers do not know do they survive?
# The five controllers of seed 001 (IA-PB, IA-ID, adaptive sliding mode, r-α, classical
# robust), tuned as in giusti_ia_pb_vs_benchmarks / giusti_ia_id_vs_classical, on the
# same ur5 stand-in, uncertainty set and disturbance, one 10 s lap of a Fourier trajectory.
# This file is the base case (no unmodelled dynamics); experiments/make_readme.py sweeps
# `unmodelled:` over it (actuation delay 0-8 ms, joint stiffness ∞ down to 300 N·m/rad,
# a Stribeck peak 0-8 N·m) and tabulates the margin at which each controller first leaves
# the ε-ball (0.1 rad) after settling or diverges (experiments/README.md, "Robustness margins").
name: robustness_margins
description: seed-001 controllers on ur5 against unmodelled delay, joint elasticity and Stribeck friction (the sweep is make_readme.py's)
seed: 1
robot: ur5
uncertainty:
  scale: 0.1
  payload: {link: tool, mass: [0.0, 3.0]}
  friction:
    armature: [0.27, 0.33]     # reflected rotor inertia, kg·m² (assumed; UR does not publish it)
    viscous: [[1.8, 2.2], [1.8, 2.2], [1.8, 2.2], [0.9, 1.1], [0.9, 1.1], [0.9, 1.1]]   # N·m·s/rad (assumed)
  disturbance: {bound: 0.5}
nominal: center
plant: random
disturbance: {kind: sinusoid, amplitude: 0.3, omega: 2.0}
trajectory:
  kind: fourier
  base_frequency: 0.1           # one lap = 10 s
  harmonics: 4
  amplitude: [0.9, 0.5, 0.7, 0.8, 0.8, 1.0]
  offset: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
  seed: 7
sensors:
  dt: 0.004                     # seed 001's 4 ms sampling
  velocity: {kind: moving_average, window: 4}
  quantization: 1.0e-5
simulation:                     # substeps: default, h = 1 ms (the sweep's delays are whole substeps;
                                #   elastic and friction levels get more, robctl.plant.plant_substeps)
  settle_time: 5.0              # "after settling": the second half of the lap
  epsilon: 0.1                  # the margin's ε-ball, rad (seed 001's 0.015 rad is IA-PB's own ε below:
                                #   only IA-PB and IA-ID come near it on this plant, see README)
unmodelled: {}                  # the sweep sets delay.actuation, elastic, friction here
controllers:
  - kind: ia_pb
    variant: robust_performance
    k_r: 15
    kappa_p: 1
    phi_p: 1
    kappa_i: 2
    phi_i: 500
    epsilon: 0.015
  - kind: ia_id
    kp: 225
    kd: 19.5
    q_weights: [10, 1]
    kappa_p: 3
  - kind: adaptive_sliding_mode
    Lambda: [25, 40, 25, 25, 25, 25]
    Q: [25, 40, 25, 25, 25, 25]
    alpha: [0.07, 0.3, 0.3]
  - kind: r_alpha
    r: 5
    alpha: 10
  - kind: classical_robust
    kp: 225
    kd: 19.5
    q_weights: [10, 1]
    delta: 0.4
