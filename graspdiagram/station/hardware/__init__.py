"""The hardware station: the simulated station's ports over LCM driver messages.

`station.HardwareStation` is what make_station(scenario, hardware=True) returns. One module
per concern: the bus and channel names (bus), the clocks that stamp and judge freshness
(clock), the Panda (panda: drake-franka-driver's lcmt_panda_*), the Gen3 (gen3: lcmt_jaco_*),
the grippers over lcmt_schunk_wsg_* (gripper), the cameras over lcmt_image_array (camera), the
joint-target limits and hold (command_gate), the freshness watchdog (watchdog) and what each
link gives the station (links).
"""
