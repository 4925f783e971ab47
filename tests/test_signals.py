"""Signals end a run promptly with cleanup; no child process or server outlives its parent."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import in_process

EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


def children(pid: int) -> list[int]:
    """Processes whose parent is pid (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def cpu_seconds(pid: int) -> float:
    """User and system time pid has used so far (0 once it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_until(condition, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def start(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "rrp_arm", *args],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_killing_report_leaves_no_sweep_worker_and_no_folder(tmp_path, signum):
    out = tmp_path / "out"
    proc = start("report", "--out", str(out))
    # Wait for the forked sweep worker, then interrupt the report in the middle of its work.
    assert wait_until(lambda: children(proc.pid), 30), "no sweep worker started"
    workers = children(proc.pid)
    # Not a fixed delay: the workers are at work once they have used some CPU of their own.
    assert wait_until(lambda: sum(map(cpu_seconds, workers)) >= 0.2, 60), "no worker computed"
    assert proc.poll() is None, "the report ended before it could be interrupted"
    proc.send_signal(signum)
    # communicate() reaches EOF only when every holder of the pipes is gone (a `| tee` waits
    # for the same).
    stdout, stderr = proc.communicate(timeout=10)
    assert wait_until(lambda: not any(alive(w) for w in workers), 5), "a sweep worker survived"
    if signum == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == EXIT[signum], stderr
        assert stderr.splitlines()[-1] == f"rrp-arm: interrupted by {signal.Signals(signum).name}"
        assert "Traceback" not in stderr
        assert not out.exists()  # a new folder, not committed: nothing left


def listening(port: int) -> bool:
    with socket.socket() as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_killing_view_stops_its_server(signum):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = start("view", "--no-open", "--port", str(port))
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.startswith("meshcat viewer: http://127.0.0.1:"), proc.stderr.read()
    assert wait_until(lambda: listening(port), 10)
    servers = children(proc.pid)
    assert servers, "no meshcat server child"
    proc.send_signal(signum)
    proc.communicate(timeout=10)
    assert wait_until(lambda: not listening(port), 5), "the meshcat server still listens"
    assert wait_until(lambda: not any(alive(s) for s in servers), 5)
    if signum != signal.SIGKILL:
        assert proc.returncode == EXIT[signum]


def test_a_live_viewer_left_open_stops_its_server_at_exit():
    code = (
        "from rrp_arm.app.live import LiveViewer\n"
        "from rrp_arm.arm.model import load_arm\n"
        "viewer = LiveViewer(load_arm())\n"
        "viewer.display([0.3, -0.5, 0.2])\n"
        "print(viewer.url, flush=True)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60)  # fmt: skip
    assert result.returncode == 0, result.stderr
    port = int(result.stdout.strip().rsplit(":", 1)[1].split("/")[0])
    assert wait_until(lambda: not listening(port), 5), "the server outlived the script"


def test_a_signal_during_a_run_leaves_the_previous_results_whole(tmp_path, capsys):
    out = tmp_path / "out"
    # The previous results: the command line in this process; the interrupted run in its own.
    code, _, err = in_process(capsys, ["run", "nominal", "--tables-only", "--out", str(out)])
    assert code == 0, err
    before = {p: p.read_bytes() for p in out.rglob("*.csv")}
    proc = start("run", "--controller", "all", "--out", str(out), "--force")
    # Once it has locked the folder and staged, it is computing: interrupt it there.
    stage = out / ".rrp-arm" / "stage"
    assert wait_until(lambda: stage.exists() or proc.poll() is not None, 60), "never staged"
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=10)
    assert proc.returncode == 143
    assert {p: p.read_bytes() for p in out.rglob("*.csv")} == before
    assert sorted(p.name for p in (out / ".rrp-arm").iterdir()) == ["lock", "manifest.json"]


def test_a_signal_whose_exception_python_swallowed_still_stops_the_run(
    tmp_path, monkeypatch, capsys
):
    # Python ignores an exception raised in a weakref callback or __del__: the handler records
    # the signal too, and the run stops before its output folder commits.
    from rrp_arm import _process
    from rrp_arm.app.cli import main
    from rrp_arm.io import writers

    real = writers.write_study

    def swallowed(*args, **kwargs):
        real(*args, **kwargs)
        _process._RECEIVED.append(signal.SIGTERM)  # as the handler does, its exception then lost

    monkeypatch.setattr(writers, "write_study", swallowed)
    out = tmp_path / "out"
    assert main(["run", "nominal", "--tables-only", "--out", str(out)]) == 128 + signal.SIGTERM
    assert capsys.readouterr().err.splitlines() == ["rrp-arm: interrupted by SIGTERM"]
    assert not out.exists()


def test_ctrl_c_while_the_libraries_load_is_one_line(tmp_path):
    # Half a second of imports comes before the command line's signal handlers: a Ctrl-C then
    # is caught by the entry point, not printed as Python's traceback.
    proc = start("run", "nominal", "--tables-only", "--out", str(tmp_path / "out"))

    def loading() -> bool:  # numpy's extension mapped: the imports are under way
        try:
            return "numpy" in Path(f"/proc/{proc.pid}/maps").read_text()
        except OSError:
            return False

    # Not a fixed delay: on a loaded machine it may pass the run's end, or Python's start-up.
    assert wait_until(lambda: loading() or proc.poll() is not None, 30)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode in (130, -signal.SIGINT), stderr  # -2: before Python ran anything
    assert "Traceback" not in stderr
    assert len(stderr.splitlines()) <= 1, stderr
    assert not (tmp_path / "out").exists()


def test_a_signal_handled_once_does_not_interrupt_a_later_write(tmp_path):
    from rrp_arm._process import pending_signal, signals_raise
    from rrp_arm.exceptions import Interrupted
    from rrp_arm.io.output import OutputFolder

    with pytest.raises(Interrupted), signals_raise():
        os.kill(os.getpid(), signal.SIGTERM)
    assert pending_signal() is None
    with OutputFolder(tmp_path / "out") as folder:  # its commit asks for a pending signal
        (folder.stage / "summary.json").write_text("{}")
        folder.commit()
    assert (tmp_path / "out" / "summary.json").read_text() == "{}"
