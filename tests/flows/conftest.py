"""Prefect for the flow tests: a private PREFECT_HOME (its own SQLite database), analytics off, and a
patient ephemeral server (it can take over 20 s to start on a busy 2-core machine). The PREFECT_HOME
folder is removed at exit (registered first, so it runs after Prefect's own exit handlers stop its server)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

os.environ["PREFECT_HOME"] = tempfile.mkdtemp(prefix="dexcopilot-prefect-")
atexit.register(shutil.rmtree, os.environ["PREFECT_HOME"], ignore_errors=True)
os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "180")
os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
os.environ.setdefault("DO_NOT_TRACK", "1")
os.environ.setdefault("PREFECT_LOGGING_LEVEL", "WARNING")
os.environ.pop("PREFECT_API_URL", None)
