# PUMA 560 (first three joints, wrist locked) under computed torque built on a
# nominal model at 80 % of the actual parameters, tracking the critically damped
# step reference of seed 003 (Mahmoud & Kotob), case 2:
#   q_d,i(t) = (pi/2) [1 - (1 + 5 t) e^(-5 t)],  i = 1, 2, 3.
# The seed's step takes joint 3 to pi/2 rad, past the real arm's joint-3 range [-225, 45] deg
# (the toolbox's qlim, in robots/puma560.urdf): `robctl validate` and `robctl run` warn of it.
# The seed's simulation study ignores the range; robctl follows the seed, and the URDF the robot.
name: puma560_computed_torque
description: seed 003 case-2 reference, computed torque on a nominal model at 80 % of actual
seed: 0
robot: puma560
plant: urdf              # the actual parameters: Armstrong-Khatib-Burdick (robots/puma560.yaml)
nominal: 0.8             # 80 % of every actual parameter (seed 003 Sec. 4.2)
trajectory:
  kind: critically_damped_step
  start: 0.0
  amplitude: 1.5707963267948966
  omega_n: 5.0
  duration: 3.0
sensors:
  dt: 0.005              # seed 003 case 2 samples at 5 ms
controller:
  kind: computed_torque
  kp: 100
  kd: 20
