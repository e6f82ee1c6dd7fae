"""Driver bridges: small processes on the robot computer between the hardware station's LCM
messages and the vendors' libraries (`graspdiagram driver panda|gen3|realsense`).

They keep drake-franka-driver's rules: a command counts only while its wall-clock utime is
within the expiry, a command for another control mode is refused, and without a valid command
the arm holds (Panda: the joints measured when the hold began; Gen3: zero joint speed).

backends (what a vendor backend must offer: small protocols, so the LCM side is tested with
fakes), rules (freshness and the hold), gripper (lcmt_schunk_wsg_* <-> a gripper backend), panda
and gen3 (the arm bridges), franka and kortex (the vendor backends, each importing its library
lazily), rate_limit (joint targets stepped within velocity and acceleration limits at 1 kHz),
realsense (colour + aligned depth -> lcmt_image_array) and loop (running a bridge at its rate).
"""
