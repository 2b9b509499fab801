# Exact sensors and actuators: every reading is the true value of its period and every command acts as
# computed, as in a run without a sensors: section (the loop takes that exact path, bit for bit). It is the
# reference row of a study over profiles (--set sensors.profile=ideal,franka,...), and the base on which a
# single effect is studied (sensors: {profile: ideal, actuator: {delay: 1}}).
description: Exact sensors and actuators, the command applied at once (no sensors section)
simulation_dt: 0.001                 # [s] 1 kHz, the paper's control period (A: exact sensors have no rate
                                     #   of their own; this is the period a study compares the profiles with)
sensors: {}
