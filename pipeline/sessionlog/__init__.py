"""Session logs: every stream of a teleoperation session in one MCAP file that opens in Foxglove.

- format.py    topics, the clock (epoch + session time), camera codec settings and their PSNR bound, message codecs
- schemas.py   the protobuf schemas: Foxglove's (from foxglove-sdk) and the project's dexcopilot.* ones
- video.py     camera streams: H.264 (foxglove.CompressedVideo), JPEG or PNG (foxglove.CompressedImage)
- recorder.py  SessionRecorder: writes a log while a session runs, closed even when the session dies
- reader.py    reads a log back (streams, metadata, VR samples, damage); `python -m pipeline.sessionlog.reader LOG`
- replay.py    a recorded session's VR stream as an operator input

docs/session_logs.md describes the format; pipeline/data/mcap_convert.py turns a log into the
30 Hz frames of a LeRobot dataset.
"""
