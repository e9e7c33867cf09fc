"""An entry point ends without the interpreter's teardown (`pipeline.errors.end_process`), yet nothing
the teardown would have done that matters is lost: buffered output, exit handlers, running threads."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _entry_point(tmp_path: Path, body: str) -> subprocess.CompletedProcess:
    script = tmp_path / "entry.py"
    script.write_text("import atexit, sys, tempfile, threading, time\nfrom pipeline.errors import exit_on_error\n"
                      + textwrap.dedent(body) + "\nexit_on_error(main)\n")  # fmt: skip
    return subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=60,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})  # fmt: skip


def test_buffered_output_and_exit_handlers_survive(tmp_path):
    done = tmp_path / "atexit.txt"
    r = _entry_point(tmp_path, f"""
        def main():
            atexit.register(lambda: open({str(done)!r}, "w").write("ran"))
            folder = tempfile.TemporaryDirectory()  # removed by its weakref.finalize at exit
            open({str(tmp_path / "folder.txt")!r}, "w").write(folder.name)
            print("x" * 5000, end="")  # a pipe: block-buffered, nothing written yet
            sys.stderr.write("still here")
            return 3
    """)
    assert r.returncode == 3, r.stderr
    assert r.stdout == "x" * 5000 and r.stderr == "still here"
    assert done.read_text() == "ran"
    assert not Path((tmp_path / "folder.txt").read_text()).exists()


def test_a_non_daemon_thread_is_waited_for(tmp_path):
    out = tmp_path / "thread.txt"
    r = _entry_point(tmp_path, f"""
        def late():
            time.sleep(0.5)
            open({str(out)!r}, "w").write("finished")

        def main():
            threading.Thread(target=late).start()
            return {{"a": "report"}}  # not an int: status 0
    """)
    assert r.returncode == 0, r.stderr
    assert out.read_text() == "finished"


def test_an_error_still_ends_with_one_line_and_status_2(tmp_path):
    r = _entry_point(tmp_path, """
        from pipeline.errors import ConfigError

        def main():
            raise ConfigError("params.yaml: key 'seed': expected int")
    """)
    assert r.returncode == 2 and r.stderr.strip() == "error: params.yaml: key 'seed': expected int"
