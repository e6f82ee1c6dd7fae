"""The robot station: one arm, its gripper and wrist camera, simulated or real, same ports.

`graspdiagram.station.factory.make_station` builds one. This package file imports nothing, so
that light modules (arms, ports) load without pydrake.
"""
