"""Python code generated from proto/rarbot/robot/v1/robot.proto (messages: ``robot_pb2``;
client stubs and servicers: ``robot_pb2_grpc``). Checked in, never edited by hand: after a
change to the .proto run ``python -m rarbot.robots.proto.regenerate`` (a test fails while the
two disagree)."""
