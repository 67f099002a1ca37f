# Seed 001 (Giusti, Liu, Althoff) §IV, before Fig. 6: "choose test cases that bring the most
# probable improvements using Bayesian optimization. The resulting Gaussian process model is then
# also used as a test end criterion" — built, on the ur5 stand-in with the §IV-C set of
# giusti_identify_then_ia_pb.yaml (the prior: ±10 % on every body parameter, 0–3 kg payload,
# armature and viscous friction boxes, ±0.5 N·m) and the same true robot (the prior's centre
# carrying 2 kg, the 0.3 sin(2t) N·m disturbance) and sensors (4 ms, 0.05 N·m torque noise,
# 1e-5 rad encoder).
#
# A test is a 4 s sinusoid about the §IV-C posture, the same amplitude and frequency on every
# joint, tracked by computed torque on the prior's centre (the "arbitrary controller"). The test
# space has two dimensions, amplitude 0.05–1 rad and ω 0.5–3 rad/s: two dimensions keep a
# 20-test budget meaningful for a Gaussian process, and the corner (1 rad, 3 rad/s) stays
# inside ur5's limits (|q̇| ≤ 3 rad/s of 3.15, |τ| at most 121 of 150 N·m, no saturation). Each test
# is checked against the current set (the falsification objective: the worst normalised
# excess over samples and joints); a falsifying test joins the training data and the set is
# refitted. Where violations come from on this plant, measured: motions faster than the
# training data (large A·ω², where the fit's choice along directions the data did not separate
# is extrapolated), and noise extremes. With β = 1 almost every new test falsifies the set by
# a few per cent of its width (the noise), whatever it is; β = 1.2 (seed 001 §IV-D's safety
# factor) leaves the motion-driven violations, which is what a test selection can find.
#
# experiments/make_readme.py (block giusti_active_identification) runs this spec's selection
# with `identification.select.kind` bayesian and random, 10 seeds each, against the same 50
# held-out random tests. `robctl run` runs one selection (bayesian, seed 0), then IA-PB with the
# §IV-C gains on the §IV-C task, told the set found.
name: giusti_active_identification
description: seed 001 §IV — choose identification tests by Bayesian optimisation, stop on a calibrated probability of failure (ur5, §IV-C set)
seed: 1
robot: ur5
uncertainty:                    # the prior ("manually determined bounds"), as giusti_identify_then_ia_pb
  scale: 0.1
  payload: {link: tool, mass: [0.0, 3.0]}
  friction:
    armature: [0.27, 0.33]      # reflected rotor inertia, kg·m² (assumed; UR does not publish it)
    viscous: [[1.8, 2.2], [1.8, 2.2], [1.8, 2.2], [0.9, 1.1], [0.9, 1.1], [0.9, 1.1]]   # N·m·s/rad
  disturbance: {bound: 0.5}
nominal: center
plant: {payload: 2.0}
disturbance: {kind: sinusoid, amplitude: 0.3, omega: 2.0}
trajectory:                     # the task of the controller run: the Fourier trajectory of §IV-C
  kind: fourier
  base_frequency: 0.05          # one lap = 20 s
  harmonics: 4
  amplitude: [0.9, 0.5, 0.7, 0.8, 0.8, 1.0]
  offset: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
  seed: 7
  repeat: 3
sensors:
  dt: 0.004                     # the paper's 4 ms sampling
  velocity: {kind: moving_average, window: 4}
  quantization: 1.0e-5
  torque_noise: 0.05            # motor-current torque measurement, N·m (std)
simulation:
  settle_time: 40.0
  epsilon: 0.015
controller:
  kind: ia_pb
  variant: robust_performance
  k_r: 15
  kappa_p: 1
  phi_p: 1
  kappa_i: 2
  phi_i: 500
  epsilon: 0.015
  integral_start: 20.0
identification:
  controller: {kind: computed_torque, kp: 100, kd: 20}   # "an arbitrary controller"
  fit:
    structure: uncertainty      # the prior's generators; the identified set lies inside it
    norm: 1
    safety_factor: 1.2          # β of seed 001 §IV-D (see above: β = 1 makes every test fail on noise)
    filter: {method: butterworth, cutoff_hz: 10.0}
  select:
    kind: bayesian
    space:
      trajectory: {kind: sinusoid, offset: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], phase: 0.0, duration: 4.0}
      bounds:
        amplitude: [0.05, 1.0]  # rad, every joint
        omega: [0.5, 3.0]       # rad/s, every joint
    budget: 20
    initial: 4
    batch: 1
    stop_probability: 0.05
    seed: 0
