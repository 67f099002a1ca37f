# Sidecar of rled1.urdf (schema: robctl.robots.RobotSidecar; motors: robctl.motors.MotorSpec).
description: "Single-link direct-drive arm with a brushed DC motor (RLED benchmark of seed 004)"
source: >-
  Seed 004_7707b4f7c75821ae.txt (Trusca, Lazea, Dobra) Sec. IV simulates "a single-link
  direct-driven manipulator actuated by a brushed DC motor ... similar to [Su et al. 1995]"
  and prints no numbers. robctl uses the single-link brush-DC benchmark of the RLED
  literature, commonly attributed to Dawson, Carroll & Schneider, "Integrator backstepping
  control of a brush DC motor turning a robotic load", IEEE TCST 2(3), 1994:
  J = 1.625e-3 kg m^2, m = 0.506 kg, L0 = 0.305 m, M0 = 0.434 kg, R0 = 0.023 m,
  B0 = 16.25e-3 N m s/rad, L = 25e-3 H, R = 5 ohm, K_T = 0.9 N m/A, K_B = 0.9 V s/rad,
  g = 9.81 m/s^2. The values were cross-checked against two independent public
  re-implementations of that benchmark (Su et al. 1995 itself was not available).
notes:
  - "Model: M q'' + B0 q' + N sin q = K_T I, L I' + R I + K_B q' = v, with M = J + m L0^2/3 + M0 L0^2 + 2 M0 R0^2/5 = 0.05778 kg m^2 and N = (m L0/2 + M0 L0) g = 2.0555 N m."
  - "Voltage limit 24 V: robctl's choice (a common supply; the benchmark gives none). Tracking 1 + sin(t) needs about 12 V."
  - "Default uncertainty (robctl's choice): an extra point mass of 0-0.2 kg at the load, viscous friction 0.01-0.025 N m s/rad, rotor inertia +-20 %, R and L +-20 %, K_B and K_T +-10 %."
joints:
  joint1: {armature: 1.625e-3, viscous: 16.25e-3, coulomb: 0.0,   # J and B0 of the benchmark
           torque_per_amp: 0.9}   # N·m/A: K_T × gear ratio 1 (logs of motor current, `identify --effort current`)
motors:
  joint1: {R: 5.0, L: 0.025, K_B: 0.9, K_T: 0.9, gear_ratio: 1.0, voltage_limit: 24.0}
uncertainty:
  payload: {link: load, mass: [0.0, 0.2]}
  friction:
    viscous: [0.01, 0.025]
    armature: [1.3e-3, 1.95e-3]
  motors:
    R: [4.0, 6.0]
    L: [0.02, 0.03]
    K_B: [0.81, 0.99]
    K_T: [0.81, 0.99]
