# A hobby serial-bus servo arm (so100/so101 class, Feetech STS3215 servos): 12-bit magnetic encoders,
# the contact force estimated from the servos' load (motor current) readings (source: joint_torque), a
# coarse torque command and the lag and delay of a half-duplex serial bus loop.
# NOTE: such an arm is polled at ~500 Hz at best: simulation_dt below. A profile changes the scenario's
# control period only where it asks for it (simulation.dt: profile); else set simulation.dt: 0.002.
# Backlash (<= 0.5 deg in the datasheet, ~1 deg measured: S2) is not modelled by this layer.
# Sources (S) were read; assumptions (A) say why they are plausible. Check them against your servos.
#   S1 Robonine, "Testing of Feetech STS3215 Servomotor: Backlash, Repeatability, and Torque": 12-bit magnetic
#      encoder, 4096 steps per turn (0.088 deg); 1:345 gearbox; 30 kg cm stall torque at 12 V (C018).
#      https://robonine.com/testing-of-feetech-sts3215-servomotor-backlash-repeatability-and-torque
#   S2 SO-ARM100 issue #134, "Feetech STS3215 servos has around 1 degree real backlash": 4096 steps per turn
#      read over UART; 20-30 counts of position error under load. https://github.com/TheRobotStudio/SO-ARM100/issues/134
#   S3 Feetech STS memory table (JuXi wiki): TTL single-bus at 1 Mbps by default (38400 bps to 1 Mbps).
#      https://wiki.juxitech.com/en/tutorials/accessories/feetech/Feetech-Magnetic_Encoder_STS_Servo-Memory_Table_Analysis.html
#   S4 Robonine, "Feetech STS3250 Smart Actuator" (the same family's datasheet): position update rate 1 ms at most.
#      https://robonine.com/feetech-sts3250-smart-actuator-evaluation-of-accuracy-torque-and-backlash
description: so100/so101-class arm of Feetech STS3215 serial-bus servos (12-bit encoders, current-based torque)
simulation_dt: 0.002                 # [s] (A: a sync read and a sync write of 6 servos at 1 Mbps (S3) take
                                     #   ~1 ms of bus time, and a servo updates its position every 1 ms (S4))
sensors:
  joint_position:
    counts_per_rev: 4096             # 12 bits (S1, S2)
    delay: 1                         # [periods] (A: the position read is one bus transaction old, S4)
  force:
    source: joint_torque             # from the servos' load readings (A: these arms carry no F/T sensor)
    torque_noise_std: 0.06           # [N m] per joint (A: ~2 % of the 2.94 N m stall torque (S1): a current
                                     #   reading through a 1:345 gearbox is dominated by its friction)
    resolution: 0.1                  # [N] (A: the load reading's 0.1 % steps of the stall torque, ~3e-3 N m,
                                     #   seen at the tool through ~0.03 m of lever arm)
    lowpass: 20.0                    # [Hz] (A: the current reading is averaged over the servo's PWM cycles)
    delay: 1                         # [periods] (A: one bus transaction, as the position)
  actuator:
    delay: 1                         # [periods] (A: the command goes out on the bus after the reads)
    bandwidth: 20.0                  # [Hz] (A: the servo's internal loop and coreless motor, S4's "coreless DC",
                                     #   behind 1:345 gearing)
    resolution: 0.003                # [N m] (A: 1/1000 of the 2.94 N m stall torque (S1): the torque and
                                     #   PWM registers run 0..1000 in the memory table, S3)
