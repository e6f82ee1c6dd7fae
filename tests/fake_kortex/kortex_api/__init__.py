"""A fake of Kinova's kortex_api (the Python Kortex API, not on PyPI), for tests/test_drivers.py.

Only what graspdiagram/drivers/kortex.py uses, under Kinova's module and class names: the TCP and
UDP transports, RouterClient, SessionManager with Session_pb2.CreateSessionInfo, BaseClient
(SetServoingMode, SendJointSpeedsCommand, Stop, SendGripperCommand), BaseCyclicClient
(RefreshFeedback), the Base_pb2 / BaseCyclic_pb2 messages those take and give (field names and
enum values from Kinova's .proto files, as ros_kortex publishes them), and
Exceptions.KServerException. Messages behave like protobuf's where a caller could get them wrong:
unknown fields, composite assignment and wrong scalar types raise.

Behind them, `_fake.ARM` is one simulated Gen3 with a 2F-85 that records every call
(`ARM.calls`), checks what a real arm checks (a connected transport, a session made with its
credentials, single-level servoing, 7 joint speeds within the limits) and can be told to fail
(`ARM.fail_on`, `ARM.drop_sessions`). Not Kinova's code: `_fake` and `_protobuf` are this fake's own.
"""
