"""Session logs: every stream of a teleoperation session in one MCAP file that opens in Foxglove.

- format.py    topics, message schemas (Foxglove's where one fits) and codecs; docs/session_logs.md
- recorder.py  SessionRecorder: writes a log while a session runs, closed even when the session dies
- reader.py    reads a log back (streams, metadata, VR samples); `python -m pipeline.sessionlog.reader LOG`
- replay.py    a recorded session's VR stream as an operator input

pipeline/data/mcap_convert.py turns a log into the 30 Hz frames of a LeRobot dataset.
"""
