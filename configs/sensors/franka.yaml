# Franka Research 3 / Panda through the Franka Control Interface (libfranka), torque control at 1 kHz.
# The contact force is the robot's own estimate O_F_ext_hat_K, computed from the link-side joint torque
# sensors (source: joint_torque): its noise is the torque sensors' noise mapped through pinv(J^T).
# Sources (S) were read; assumptions (A) say why they are plausible. Check them against your arm.
#   S1 libfranka include/franka/robot_state.h: O_F_ext_hat_K, the estimated external wrench, and tau_J
#      (measured link-side joint torques) in every 1 kHz robot state.
#      https://github.com/frankaemika/libfranka/blob/master/include/franka/robot_state.h
#   S2 Franka FCI overview: real-time commands and measurements at 1 kHz (joint positions, link-side torque
#      sensor signals, estimated external torques and forces). https://frankaemika.github.io/docs/overview.html
#      (quoted at https://www.cnblogs.com/ai-ldj/p/18289417)
#   S3 libfranka rate_limiting.h: kMaxTorqueRate = 1000 N m/s, the torque-command rate limit
#      (franka::limitRate). https://frankaemika.github.io/docs/control_parameters.html (Limits for FR3)
#   S4 libfranka lowpass_filter.h: kDefaultCutoffFrequency = 100 Hz, the first-order filter Robot::control
#      applies to commands by default. https://docs.ros.org/en/kinetic/api/libfranka/html/namespacemembers_vars.html
#   S5 libfranka control_types.h, class franka::Torques: "Desired joint-level torques without gravity and
#      friction": the robot adds its own gravity compensation. https://docs.ros.org/en/humble/p/libfranka/generated/classfranka_1_1Torques.html
description: Franka FR3/Panda, 1 kHz FCI torque control, external wrench estimated from joint torque sensors
simulation_dt: 0.001                 # [s] 1 kHz (S2)
sensors:
  joint_position:
    counts_per_rev: 524288           # 2^19 (A: Franka publishes no joint encoder resolution; 19-bit absolute
                                     #   encoders are usual on torque-controlled cobots, and the datasheet's
                                     #   +-0.1 mm repeatability needs better than ~1e-4 rad per joint)
    noise_std: 0.0                   # (A: an absolute encoder's error is its quantisation)
    delay: 0                         # (A: q of the state that triggers the callback, S2)
  force:
    source: joint_torque             # O_F_ext_hat_K (S1)
    torque_noise_std: 0.02           # [N m] per joint (A: Franka's datasheet gives no RMS figure we could read;
                                     #   0.02 N m is the order of the torque sensor resolution Franka advertises)
    bias: 0.0
    lowpass: 10.0                    # [Hz] (A: the estimate is filtered; the datasheet's force controller
                                     #   bandwidth, 10 Hz at -3 dB under a 1 kHz loop, quoted at
                                     #   https://thecolony.cc/post/2975ea64-2aa4-432b-8fca-0ef26943b0b5, bounds it)
    delay: 0
  actuator:
    delay: 1                         # [periods] (A: the torque returned by the 1 ms callback acts in the next cycle)
    bandwidth: 100.0                 # [Hz] libfranka's default command low-pass (S4)
    rate_limit: 1000.0               # [N m/s] kMaxTorqueRate (S3)
    resolution: 0.0
    adds_gravity: true               # the command excludes gravity, which the arm adds itself (S5); the rate
                                     #   limit and the low-pass act on the command without it (S3, S4)
