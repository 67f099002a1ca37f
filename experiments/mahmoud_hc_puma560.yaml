# Seed 003 (Mahmoud & Kotob 1995), case 2: the first three joints of the PUMA 560
# under the hyperstable controller (HC), with the fixed parameter estimate at 80 %
# of the actual values, Q = diag(1000, 1000, 1000, 10, 10, 10), 5 ms sampling and
#   q_d,i(t) = (pi/2) [1 - (1 + 5 t) e^(-5 t)],  i = 1, 2, 3.
# The paper compares HC with its RNC (Mahmoud's Corless-Leitmann robust nonlinear
# controller) and AMFC; robctl's stand-ins are `classical_robust` (the robust
# inverse dynamics of seed 001 Sec. IV-A-1, same structure as RNC) with a small and
# a larger boundary layer, and `computed_torque` (no robust term). Paper: max
# tracking error 0.0016 rad (HC), 0.0042 (RNC), 0.007 (AMFC). See experiments/README.md.
# The seed's step takes joint 3 to pi/2 rad, past the real arm's joint-3 range [-225, 45] deg
# (the toolbox's qlim, in robots/puma560.urdf): `robctl validate` and `robctl run` warn of it.
# The seed's simulation study ignores the range; robctl follows the seed, and the URDF the robot.
name: mahmoud_hc_puma560
description: seed 003 case 2, PUMA 560 (3 joints), nominal 80 % of actual, HC vs classical robust vs CT
seed: 0
robot: puma560
# Not given in the seed: robctl's choice of the set the controllers are told:
# every body parameter within +-20 % of the actual (URDF) value.
uncertainty:
  scale: 0.2
plant: urdf              # the actual parameters (robots/puma560.yaml; not the seed's theta_1..25)
nominal: 0.8             # the fixed estimate: 80 % of every actual parameter (Sec. 4.2)
trajectory:
  kind: critically_damped_step
  start: 0.0
  amplitude: 1.5707963267948966
  omega_n: 5.0
  duration: 3.0
sensors:
  dt: 0.005              # 5 ms (Sec. 4.2)
controllers:
  # A0, A1 are not given in the seed: kp = 100, kd = 20 (critically damped at 10 rad/s)
  # for every controller.
  - kind: hyperstable
    label: HC
    kp: 100
    kd: 20
    Q: [1000, 1000, 1000, 10, 10, 10]
  - kind: classical_robust
    label: RNC_delta0.01
    kp: 100
    kd: 20
    q_weights: [1000, 1000, 1000, 10, 10, 10]
    nominal_inertia: model
    delta: 0.01
  - kind: classical_robust
    label: RNC_delta0.1
    kp: 100
    kd: 20
    q_weights: [1000, 1000, 1000, 10, 10, 10]
    nominal_inertia: model
    delta: 0.1
  - kind: computed_torque
    label: CT
    kp: 100
    kd: 20
