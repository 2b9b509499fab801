# Universal Robots e-Series (UR3e/UR5e/UR10e/UR16e) through RTDE at 500 Hz, with the flange's built-in
# force/torque sensor (source: ft).
# NOTE: a UR runs at 500 Hz: simulation_dt below. A profile changes the scenario's control period only where
# it asks for it (simulation.dt: profile); else set simulation.dt: 0.002.
# Sources (S) were read; assumptions (A) say why they are plausible. Check them against your arm.
#   S1 UR manual, Real-Time Data Exchange (RTDE): the controller's data synchronisation interface.
#      https://www.universal-robots.com/manuals/EN/HTML/SW10_10/Content/Prod-RTDE/Real_Time_Data_Exchange_RTDE.htm
#   S2 Universal_Robots_Client_Library PR #85: RTDE runs by default at the controller's maximum frequency,
#      125 Hz (CB3) or 500 Hz (e-Series). https://github.com/UniversalRobots/Universal_Robots_Client_Library/issues/85
#   S3 UR forum, "Internal Force Sensor properties": a UR's internal force reading against a Robotiq FT 300
#      (std 3.6 N against 0.6 N while holding a load); UR staff: precision +-10 N, +-5 N m (CB-series,
#      current based). https://forum.universal-robots.com/t/internal-force-sensor-properties/229
#   S4 Trochimczuk et al., "Experimental Evaluation of UR5e Collaborative Robot Force Control in Low-Force
#      Applications", Sensors 26 (2026) 1709, doi:10.3390/s26051709: mean deviation ~0.38 N over 1-10 N set points.
description: UR e-Series, 500 Hz RTDE, flange force/torque sensor
simulation_dt: 0.002                 # [s] 500 Hz (S2); set simulation.dt to it
sensors:
  joint_position:
    counts_per_rev: 262144           # 2^18 (A: UR publishes no encoder resolution; its +-0.03 mm pose
                                     #   repeatability over a ~0.85 m reach needs ~4e-5 rad, i.e. 17-18 bits)
    delay: 0
  force:
    source: ft
    noise_std: 1.2                   # [N] (A: the e-Series datasheet's F/T "precision" of 3.5 N (UR5e; not read
                                     #   here) taken as a +-3 sigma band; S3 shows the CB-series estimate noisier,
                                     #   S4 that the e-Series force loop holds ~0.4 N on average, i.e. after filtering)
    bias: 0.0                        # (A: zeroed at the start of the task, as UR's "zero FT sensor" does)
    resolution: 0.1                  # [N] (A: the order of the RTDE actual_TCP_force's visible steps)
    lowpass: 50.0                    # [Hz] (A: an internal filter well below the 250 Hz Nyquist rate of a
                                     #   500 Hz stream)
    delay: 1                         # [periods] (A: one RTDE cycle between the sample and the controller)
  actuator:
    delay: 1                         # [periods] (A: a command sent over RTDE acts in the next 2 ms cycle)
    bandwidth: null                  # (A: the joints' current loops are far faster than 500 Hz)
