"""The hardware-simulating peer: the simulated arm, gripper and cameras speaking only the robot
side of the hardware station's LCM messages: paced to the wall clock (`graspdiagram hwsim`, at
the scenario's hardware.time_scale), or in one simulator with the station on the simulation
clock (station/hardware/clock.py).

joint_station (the simulated station driven by joint targets), panda / gen3 (each arm's driver
side and its rules: expiry, expected mode, hold), gripper (lcmt_schunk_wsg_*), cameras
(lcmt_image_array), injection (faults a rehearsal can switch on), peer (the Diagram), startup
(the cameras' first frames before the arm's status), pacing (running it in real time, or a
fraction of it, and saying when it falls behind).
"""
