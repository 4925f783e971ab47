"""The output contract: a user's files are never lost, runs commit whole, runs do not merge.

Each test is named after a class of failure that the contract rules out.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import stat
import sys
from pathlib import Path

import pytest

from rrp_arm.app.cli import main
from rrp_arm.exceptions import OutputError
from rrp_arm.io import output, output_file
from rrp_arm.io.output import INTERNAL, OutputFolder, recover
from rrp_arm.io.output_file import write_output_file


def write_run(out: Path, files: dict[str, str], *, force: bool = True) -> None:
    """A run that writes these files (relative path -> text) through the contract."""
    with OutputFolder(out, force=force) as folder:
        for rel, text in files.items():
            (folder.stage / rel).parent.mkdir(parents=True, exist_ok=True)
            (folder.stage / rel).write_text(text)
        folder.commit()


def tree(root: Path) -> dict[str, str]:
    """Every file below root except rrp-arm's own records, with its text."""
    return {
        p.relative_to(root).as_posix(): p.read_text()
        for p in sorted(root.rglob("*"))
        if p.is_file() and INTERNAL not in p.relative_to(root).parts
    }


OLD = {"summary.json": "old", "nominal/pd/simulation.csv": "old pd", "plan/plan.csv": "old plan"}
NEW = {"summary.json": "new", "nominal/open-loop/simulation.csv": "new ol", "plan/plan.csv": "new"}


def test_force_keeps_a_users_files_inside_and_beside_the_outputs(tmp_path):
    out = tmp_path / "out"
    write_run(out, OLD)
    (out / "nominal" / "my_notes.txt").write_text("mine")
    (out / "notes.txt").write_text("mine too")
    write_run(out, NEW)
    assert tree(out) == NEW | {"nominal/my_notes.txt": "mine", "notes.txt": "mine too"}
    assert not (out / "nominal" / "pd").exists()  # the old run's own folder, now empty, went


@pytest.mark.parametrize(
    ("entry", "make"),
    [
        ("summary.json", lambda p: p.mkdir()),  # a user's folder bearing an output's name
        ("nominal/open-loop/simulation.csv", lambda p: p.write_text("mine")),
        ("plan", lambda p: p.write_text("a file where a folder goes")),
    ],
)
def test_force_refuses_a_users_entry_where_an_output_goes(tmp_path, entry, make):
    out = tmp_path / "out"
    write_run(out, {"other.txt": "x"})
    (out / entry).parent.mkdir(parents=True, exist_ok=True)
    make(out / entry)
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    with pytest.raises(OutputError) as info:
        write_run(out, NEW)
    assert str(out / entry) in str(info.value)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before


def test_finishing_a_killed_commit_keeps_what_the_user_did_meanwhile(tmp_path, monkeypatch):
    # Killed after the commit point: the journal stays for the next command to finish. Before
    # it does, the user edits an old output and puts a file where a new one goes: both stay.
    out = tmp_path / "out"
    write_run(out, OLD)
    real = output._roll_forward

    def killed(root, journal):
        raise RuntimeError("killed")  # as SIGKILL: no move made, the journal left behind

    monkeypatch.setattr(output, "_roll_forward", killed)
    with pytest.raises(RuntimeError, match="killed"):
        write_run(out, NEW)
    assert (out / INTERNAL / "journal.json").exists()
    (out / "summary.json").write_text("edited by hand")
    (out / "nominal" / "open-loop").mkdir(parents=True)
    (out / "nominal" / "open-loop" / "simulation.csv").write_text("mine")
    monkeypatch.setattr(output, "_roll_forward", real)
    recover(out)  # what the next rrp-arm command on the folder does first
    assert tree(out) == {"summary.json": "edited by hand", "plan/plan.csv": "new",
                         "nominal/open-loop/simulation.csv": "mine"}  # fmt: skip
    manifest = json.loads((out / INTERNAL / "manifest.json").read_text())
    assert set(manifest["files"]) == {"plan/plan.csv"}  # the user's are not rrp-arm's


def test_force_refuses_an_output_the_user_changed(tmp_path):
    out = tmp_path / "out"
    write_run(out, OLD)
    (out / "summary.json").write_text("edited by hand")  # it is the user's now
    with pytest.raises(OutputError, match="did not write \\(or changed since\\)"):
        write_run(out, NEW)
    assert (out / "summary.json").read_text() == "edited by hand"


def test_an_edit_with_the_same_stat_is_still_the_users(tmp_path):
    # On a file system that keeps whole seconds, an edit in the second of the write keeps the
    # inode, the size and the time: only the content tells.
    out = tmp_path / "out"
    write_run(out, OLD)
    path = out / "summary.json"
    before = path.stat()
    with path.open("r+") as fh:
        fh.write("OLD")
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))
    same = (path.stat().st_ino, path.stat().st_size, path.stat().st_mtime_ns)
    assert same == (before.st_ino, before.st_size, before.st_mtime_ns)
    with pytest.raises(OutputError, match="did not write \\(or changed since\\)"):
        write_run(out, NEW)
    assert path.read_text() == "OLD"


def test_force_refuses_another_runs_outputs_naming_that_run(tmp_path):
    # A report's sweep/ is the report's (its manifest lists the files): a sweep run into it
    # with --force must leave them, and say whose they are.
    out = tmp_path / "out"
    write_run(out, {"summary.json": "report", "sweep/M.csv": "report's sweep"})
    (out / "sweep").joinpath("mine.txt").write_text("mine")
    with pytest.raises(OutputError, match=f"belongs to the rrp-arm output {out} "):
        write_run(out / "sweep", {"M.csv": "another sweep"})
    assert tree(out) == {"summary.json": "report", "sweep/M.csv": "report's sweep",
                         "sweep/mine.txt": "mine"}  # fmt: skip
    # A file no output lists is still the user's, whatever the folders around it hold.
    with pytest.raises(OutputError, match="did not write \\(or changed since\\)"):
        write_run(out / "sweep", {"mine.txt": "another sweep"})


def test_force_names_an_output_inside_the_folder_too(tmp_path):
    # The reverse case: a sweep written on its own into out/sweep, then a report over out.
    out = tmp_path / "out"
    write_run(out, {"summary.json": "report"})
    write_run(out / "sweep", {"M.csv": "a sweep of its own"}, force=False)
    with pytest.raises(OutputError, match=f"belongs to the rrp-arm output {out / 'sweep'} "):
        write_run(out, {"summary.json": "report again", "sweep/M.csv": "the report's sweep"})
    assert tree(out) == {"summary.json": "report", "sweep/M.csv": "a sweep of its own"}


@pytest.mark.parametrize("record", ["fifo", "device", "too large", "nested too deep", "folder"])
def test_records_of_folders_around_claim_nothing_and_never_hang(tmp_path, monkeypatch, record):
    # The owner of a file in the way is looked up in manifests others may have planted: each
    # of these must be passed over quickly (a FIFO opened for reading would block forever).
    manifest = tmp_path / INTERNAL / "manifest.json"
    manifest.parent.mkdir()
    monkeypatch.setattr(output_file, "MAX_RECORD_BYTES", 1000)
    if record == "fifo":
        os.mkfifo(manifest)
    elif record == "device":
        manifest.symlink_to("/dev/zero")
    elif record == "too large":
        manifest.write_text(json.dumps({"files": {"out/summary.json": [0, 0, 0]}, "folders": [],
                                        "padding": "x" * 2000}))  # fmt: skip
    elif record == "nested too deep":
        manifest.write_text("[" * 100_000 + "]" * 100_000)
    else:
        manifest.mkdir()
    out = tmp_path / "out"
    write_run(out, {"summary.json": "old"})
    (out / "summary.json").write_text("edited by hand")

    def hung(*_):
        raise TimeoutError("the lookup hung")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    try:
        with pytest.raises(OutputError, match="did not write \\(or changed since\\)"):
            write_run(out, {"summary.json": "new"})
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert (out / "summary.json").read_text() == "edited by hand"


@pytest.mark.parametrize("copied", [False, True], ids=["in-place", "copied-then-recovered"])
@pytest.mark.parametrize("step", range(1, 14))
def test_a_commit_interrupted_at_any_step_recovers_whole(tmp_path, monkeypatch, step, copied):
    # A file the two runs write alike must survive too: once moved in, it is the new one.
    old, new = OLD | {"same.csv": "same"}, NEW | {"same.csv": "same"}
    out = tmp_path / "out"
    write_run(out, old)
    (out / "nominal" / "my_notes.txt").write_text("mine")
    calls = {"n": 0}
    real_replace, real_unlink = Path.replace, Path.unlink

    def failing(real):
        def call(self, *args, **kwargs):
            calls["n"] += 1
            if calls["n"] == step:
                raise KeyboardInterrupt  # a kill between two renames or removals
            return real(self, *args, **kwargs)

        return call

    monkeypatch.setattr(Path, "replace", failing(real_replace))
    monkeypatch.setattr(Path, "unlink", failing(real_unlink))
    if copied:  # killed outright: the run does not finish its commit on the way out
        monkeypatch.setattr(output, "recover", lambda root: None)
    with pytest.raises(KeyboardInterrupt):
        write_run(out, new)
    monkeypatch.setattr(Path, "replace", real_replace)
    monkeypatch.setattr(Path, "unlink", real_unlink)
    if copied:  # as cp -a copies it: new inodes, the same bytes and times
        shutil.copytree(out, tmp_path / "copy", symlinks=True)
        out = tmp_path / "copy"
    recover(out)  # what the next rrp-arm command on the folder does first
    after = tree(out)
    mine = {"nominal/my_notes.txt": "mine"}
    assert after in (old | mine, new | mine), after
    assert sorted(p.name for p in (out / INTERNAL).iterdir()) == ["lock", "manifest.json"]
    manifest = json.loads((out / INTERNAL / "manifest.json").read_text())
    assert set(manifest["files"]) == set(after) - set(mine)


def test_an_interrupted_run_leaves_no_folder_and_no_staging(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt), OutputFolder(out) as folder:
        (folder.stage / "summary.json").write_text("half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_two_runs_into_one_folder_do_not_merge(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as first:
        with pytest.raises(OutputError, match="another rrp-arm run is writing it"):
            OutputFolder(out, force=True).__enter__()
        (first.stage / "summary.json").write_text("first")
        first.commit()
    assert tree(out) == {"summary.json": "first"}


def test_a_second_run_into_a_new_folder_without_force_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    write_run(out, NEW, force=False)
    assert main(["run", "nominal", "--out", str(out)]) == 2
    assert "the folder exists" in capsys.readouterr().err
    assert tree(out) == NEW


def test_leftovers_of_a_killed_run_are_cleaned_by_the_next(tmp_path):
    out = tmp_path / "out"
    write_run(out, OLD)
    (out / INTERNAL / "stage" / "nominal").mkdir(parents=True)  # as a SIGKILL leaves them
    (out / INTERNAL / "trash").mkdir()
    write_run(out, NEW)
    assert sorted(p.name for p in (out / INTERNAL).iterdir()) == ["lock", "manifest.json"]


@pytest.mark.parametrize("kind", ["symlink", "fifo", "devnull"])
def test_single_file_outputs_write_through_special_targets(tmp_path, kind):
    if kind == "symlink":
        real = tmp_path / "real.json"
        real.write_text("old")
        target = tmp_path / "link.json"
        target.symlink_to(real)
        write_output_file(target, "new", force=True)
        assert target.is_symlink() and real.read_text() == "new"
    elif kind == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
        reader = os.open(target, os.O_RDONLY | os.O_NONBLOCK)
        try:
            write_output_file(target, "through the pipe")
            assert os.read(reader, 100) == b"through the pipe"
        finally:
            os.close(reader)
        assert stat.S_ISFIFO(target.lstat().st_mode)
    else:
        write_output_file("/dev/null", "gone")
        assert stat.S_ISCHR(Path("/dev/null").stat().st_mode)


def test_single_file_output_into_a_folder_is_refused(tmp_path, capsys):
    assert main(["urdf", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().endswith("it is a folder")


def test_failing_late_is_gone_the_output_is_checked_before_the_work(monkeypatch, capsys):
    from rrp_arm.app import commands

    def never(*args, **kwargs):
        raise AssertionError("the work started before the output was checked")

    # The simulating commands import their work when they run: patch where it is defined.
    monkeypatch.setattr("rrp_arm.study.sweep.run_sweeps", never)
    monkeypatch.setattr("rrp_arm.study.scenarios.run_study", never)
    monkeypatch.setattr(commands, "run_check", never)
    for argv in (["sweep", "--out", "/nonexistent/x"], ["report", "--out", "/proc/x"],
                 ["run", "--out", "/nonexistent/x"],
                 ["check", "--json-out", "/nonexistent/x.json"]):  # fmt: skip
        assert main(argv) == 2, argv
        assert "cannot write" in capsys.readouterr().err


def test_an_internal_error_exits_3_in_one_line(monkeypatch, capsys):
    from rrp_arm.app import commands

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(commands, "run_check", broken)
    assert main(["check"]) == 3
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "rrp-arm: internal error: ZeroDivisionError: a bug (please report it; --debug or "
        "RRP_ARM_DEBUG=1 shows the traceback)"
    ]
    assert main(["--debug", "check"]) == 3
    assert "Traceback (most recent call last)" in capsys.readouterr().err


def test_an_internal_error_in_a_worker_reads_as_in_this_process(monkeypatch, capsys):
    # Figure jobs go to whichever process is free: the same bug must read the same either way.
    from rrp_arm._process import fork_map
    from rrp_arm.app import commands

    def broken(k: int) -> None:
        if k == 1:  # in the forked child
            raise ZeroDivisionError("a bug")

    monkeypatch.setattr(commands, "run_check", lambda *a, **k: fork_map(broken, [0, 1]))
    assert main(["check"]) == 3
    assert capsys.readouterr().err.splitlines() == [
        "rrp-arm: internal error: ZeroDivisionError: a bug (please report it; --debug or "
        "RRP_ARM_DEBUG=1 shows the traceback)"
    ]
    assert main(["--debug", "check"]) == 3
    err = capsys.readouterr().err
    assert "in the worker process:" in err and 'raise ZeroDivisionError("a bug")' in err


def test_names_and_paths_with_a_newline_stay_on_one_line(tmp_path, capsys):
    bad = tmp_path / "two\nlines.toml"
    bad.write_text('[scenarios."a\\nb"]\n')
    assert main(["run", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "two\\nlines.toml" in err and "'a\\nb'" in err


def test_check_json_is_strict_and_complete(tmp_path, capsys):
    assert main(["check", "--samples", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["skew"]) == {"skew_cf", "skew_pin"}
    text = json.dumps(doc, allow_nan=False)  # would raise on NaN
    assert "NaN" not in text


@pytest.mark.skipif(sys.platform != "linux", reason="flock and prctl are Linux's")
def test_a_long_folder_name_is_accepted(tmp_path):
    out = tmp_path / ("x" * 250)
    write_run(out, {"summary.json": "ok"}, force=False)
    assert tree(out) == {"summary.json": "ok"}


def test_the_record_of_a_run_lists_exactly_its_files(tmp_path):
    out = tmp_path / "out"
    write_run(out, NEW)
    manifest = json.loads((out / INTERNAL / "manifest.json").read_text())
    assert sorted(manifest["files"]) == sorted(NEW)
    assert output.INTERNAL == ".rrp-arm"


def test_two_processes_racing_for_one_new_folder_do_not_merge(tmp_path):
    import subprocess

    out = tmp_path / "out"
    argv = [sys.executable, "-m", "rrp_arm", "run", "nominal", "--tables-only", "--out", str(out)]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]  # fmt: skip
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    codes = sorted(r[2] for r in results)
    assert codes == [0, 2], results
    refused = next(r for r in results if r[2] == 2)[1]
    assert ("another rrp-arm run is writing it" in refused) or ("the folder exists" in refused)
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["scenarios"]) == ["nominal"]


def test_a_reader_that_goes_away_ends_the_command_quietly():
    import subprocess

    proc = subprocess.Popen([sys.executable, "-m", "rrp_arm", "urdf"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    proc.stdout.close()  # like `| head` that has read enough (here: nothing)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 141, err
    assert "Traceback" not in err


def test_a_run_that_blows_up_counts_only_the_steps_it_took():
    from rrp_arm.study.config import from_dict
    from rrp_arm.study.scenarios import prepare, run_scenario

    unlimited = {"sim": {"saturate": False}}  # a saturated motor cannot make it blow up
    setup = prepare(from_dict({"control": {"omega_n": 3000.0}, **unlimited}))  # ω_n T = 3
    r = run_scenario(setup, "nominal", "pd")
    assert r.status.startswith("blow-up at t = ")
    assert r.simulation.end_time < 0.05
    assert r.simulation.nfev == 4 * round(r.simulation.end_time / 1e-3)


def test_force_never_follows_a_users_link_out_of_the_folder(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "moved"
    write_run(out, OLD)
    (out / "nominal").rename(elsewhere)  # the user moves old results away, and links them back
    (out / "nominal").symlink_to(elsewhere)
    write_run(out, {"summary.json": "new"})
    assert (elsewhere / "pd" / "simulation.csv").read_text() == "old pd"


@pytest.mark.parametrize(
    ("record", "text"),
    [
        ("manifest.json", '{"files": [], "folders": []}'),
        ("manifest.json", '{"files": {"../victim.txt": [1, 2, 3]}, "folders": []}'),
        ("journal.json", '{"old": [], "new": 3}'),
        ("journal.json", "[1, 2]"),
    ],
)
def test_a_doctored_record_is_refused_before_the_work(tmp_path, capsys, record, text):
    out = tmp_path / "out"
    write_run(out, OLD)
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    (out / INTERNAL / record).write_text(text)
    assert main(["run", "nominal", "--out", str(out), "--force"]) == 2
    assert "record is not as rrp-arm writes it" in capsys.readouterr().err
    assert victim.read_text() == "mine" and tree(out) == OLD


def test_stdout_as_a_file_output_appends_and_pipes(tmp_path):
    import subprocess

    log = tmp_path / "log.txt"
    log.write_text("header\n")
    with log.open("a") as fh:
        subprocess.run([sys.executable, "-m", "rrp_arm", "urdf", "--out", "/dev/stdout"],
                       stdout=fh, check=True, capture_output=False)  # fmt: skip
    text = log.read_text()
    assert text.startswith("header\n<?xml") and text.rstrip().endswith("</robot>")
    piped = subprocess.run([sys.executable, "-m", "rrp_arm", "urdf", "--out", "/dev/stdout"],
                           capture_output=True, text=True)  # fmt: skip
    assert piped.returncode == 0 and piped.stdout.rstrip().endswith("</robot>")


def test_a_replaced_file_keeps_its_permissions(tmp_path):
    private = tmp_path / "arm.urdf"
    private.write_text("old")
    private.chmod(0o600)
    write_output_file(private, "new", force=True)
    assert stat.S_IMODE(private.stat().st_mode) == 0o600 and private.read_text() == "new"


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry below root, rrp-arm's own included: its kind, stat and bytes (or target)."""
    found = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        body = p.readlink() if p.is_symlink() else p.read_bytes() if p.is_file() else None
        found[p.relative_to(root).as_posix()] = (st.st_mode, st.st_ino, st.st_mtime_ns, body)
    return found


def proc_state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


STOP_AT_COMMIT = """
import os, signal, sys
from rrp_arm.io import output
real = output.write_record
def write_record(path, document):
    real(path, document)
    if path.name == "journal.json":  # the commit point: stop here, the moves still to make
        os.kill(os.getpid(), signal.SIGSTOP)
output.write_record = write_record
from rrp_arm.app.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_the_lock_is_held_before_the_folder_is_touched(tmp_path):
    import subprocess
    import time

    out = tmp_path / "out"
    write_run(out, OLD)
    argv = ["run", "nominal", "--tables-only", "--out", str(out), "--force"]
    owner = subprocess.Popen(
        [sys.executable, "-c", STOP_AT_COMMIT, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    while proc_state(owner.pid) != "T":
        assert owner.poll() is None, owner.communicate()
        assert time.monotonic() < deadline, "the owner never stopped at its commit point"
        time.sleep(0.05)
    assert (out / INTERNAL / "journal.json").exists()
    before = snapshot(out)
    racers = [
        subprocess.Popen(
            [sys.executable, "-m", "rrp_arm", *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(3)
    ]
    try:
        refused = [r.communicate(timeout=120) + (r.returncode,) for r in racers]
        assert snapshot(out) == before  # no replay of the journal, nothing removed
    finally:
        os.kill(owner.pid, signal.SIGCONT)
    _, err = owner.communicate(timeout=120)
    assert owner.returncode == 0, err
    for _, stderr, code in refused:
        assert code == 2
        assert stderr.splitlines() == [
            f"rrp-arm: error: cannot write {out}: another rrp-arm run is writing it"
        ]
    files = set(tree(out))
    assert {
        "summary.json",
        "plan/plan.csv",
        "nominal/open-loop/simulation.csv",
        "nominal/open-loop/efforts.csv",
    } == files
    manifest = json.loads((out / INTERNAL / "manifest.json").read_text())
    assert set(manifest["files"]) == files
    assert sorted(p.name for p in (out / INTERNAL).iterdir()) == ["lock", "manifest.json"]


@pytest.mark.parametrize("entry", ["trash", "stage", "lock", "manifest.json", "journal.json"])
def test_links_inside_rrp_arm_are_never_followed(tmp_path, entry):
    out = tmp_path / "out"
    write_run(out, OLD)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "summary.json").write_text("mine")
    target = elsewhere if entry in ("trash", "stage") else elsewhere / "summary.json"
    (out / INTERNAL / entry).unlink(missing_ok=True)
    (out / INTERNAL / entry).symlink_to(target)
    if entry in ("trash", "stage"):  # a leftover: the link goes, never what it points to
        write_run(out, NEW)
        assert tree(out) == NEW
        assert not (out / INTERNAL / entry).is_symlink()
    else:
        with pytest.raises(OutputError, match="symbolic link") as info:
            write_run(out, NEW)
        assert str(out / INTERNAL / entry) in str(info.value)
        assert tree(out) == OLD
    assert [p.name for p in elsewhere.iterdir()] == ["summary.json"]
    assert (elsewhere / "summary.json").read_text() == "mine"


def test_a_copied_or_restored_folder_is_still_rrp_arms(tmp_path, capsys):
    import subprocess

    out, copy = tmp_path / "out", tmp_path / "copy"
    write_run(out, OLD)
    subprocess.run(["cp", "-a", str(out), str(copy)], check=True)  # new inodes, same content
    (copy / "nominal" / "my_notes.txt").write_text("mine")
    assert main(["run", "nominal", "--tables-only", "--out", str(copy), "--force"]) == 0
    files = tree(copy)
    assert files["nominal/my_notes.txt"] == "mine"
    assert "nominal/pd/simulation.csv" not in files and files["summary.json"] != "old"
    assert tree(out) == OLD


def test_an_edited_file_is_the_users_and_refused_before_computing(tmp_path, capsys, monkeypatch):
    import subprocess

    def never(*args, **kwargs):
        raise AssertionError("the work started before the folder was checked")

    monkeypatch.setattr("rrp_arm.study.scenarios.run_study", never)
    monkeypatch.setattr("rrp_arm.study.sweep.run_sweeps", never)
    out, copy = tmp_path / "out", tmp_path / "copy"
    write_run(out, OLD)
    subprocess.run(["cp", "-a", str(out), str(copy)], check=True)
    (copy / "plan" / "plan.csv").write_text("old plan, edited")  # same size is no disguise
    before = snapshot(copy)
    for argv in (["run", "nominal"], ["sweep"], ["report"]):
        assert main([*argv, "--out", str(copy), "--force"]) == 2
        assert capsys.readouterr().err.splitlines() == [
            f"rrp-arm: error: cannot write {copy / 'plan' / 'plan.csv'}: {output._NOT_OURS}"
        ]
    assert snapshot(copy) == before


@pytest.mark.parametrize("command", [["run", "nominal"], ["sweep"], ["report"]])
def test_everything_that_can_refuse_is_checked_before_computing(
    tmp_path, capsys, monkeypatch, command
):
    def never(*args, **kwargs):
        raise AssertionError("the work started before the folder was checked")

    monkeypatch.setattr("rrp_arm.study.scenarios.run_study", never)
    monkeypatch.setattr("rrp_arm.study.sweep.run_sweeps", never)
    monkeypatch.setattr("rrp_arm.app.commands.run_check", never)
    out = tmp_path / "out"
    write_run(out, {"notes.txt": "x"})
    (out / "summary.json").mkdir()  # a user's folder where every command writes a file
    assert main([*command, "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    where = out / "summary.json"
    assert err.splitlines() == [
        f"rrp-arm: error: cannot write {where}: a folder stands where rrp-arm writes a file"
    ]


def test_a_full_disk_or_a_file_size_limit_ends_in_one_line_with_exit_4(tmp_path):
    import resource
    import subprocess

    out = tmp_path / "out"
    write_run(out, OLD)
    manifest = (out / INTERNAL / "manifest.json").read_bytes()

    def limit() -> None:  # Python ignores SIGXFSZ: the write fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "rrp_arm",
            "run",
            "nominal",
            "--tables-only",
            "--out",
            str(out),
            "--force",
        ],
        capture_output=True,
        text=True,
        preexec_fn=limit,
        check=False,
    )
    assert result.returncode == 4, result.stderr
    assert result.stderr.splitlines() == [f"rrp-arm: error: cannot write {out}: File too large"]
    assert tree(out) == OLD  # the previous results, whole, and nothing left of the run
    assert (out / INTERNAL / "manifest.json").read_bytes() == manifest
    assert sorted(p.name for p in (out / INTERNAL).iterdir()) == ["lock", "manifest.json"]


def test_every_error_pickles_with_its_message_and_attributes():
    import inspect
    import pickle

    from rrp_arm import exceptions

    examples = {
        "ParameterError": ("l1", 10.0, "a finite length > 0 [m]"),
        "ShapeError": ("q", (3,), (2,)),
        "NonFiniteError": ("tau", [1.0, float("inf")]),
        "ModelError": ("arm.urdf", "no joint d3"),
        "UnknownNameError": ("scenario", "wobbly", ["nominal", "heavy-payload"]),
        "OutputError": ("out", "No space left on device"),
        "ConfigError": ("run.toml", "[plan] T = -1: expected a finite number > 0 [s]"),
        "DataError": ("rec.csv", "row 3: 'x' is not a number"),
        "PlanError": ("the path crosses theta2's lower limit at t = 0.8 s",),
        "ReachError": ((1.0, 0.0, 0.0), "it lies beyond the arm's reach"),
        "ViewerError": ("port 7000 is already in use on 127.0.0.1",),
        "RRPArmError": ("anything",),
    }
    classes = {
        name: cls
        for name, cls in vars(exceptions).items()
        if inspect.isclass(cls) and issubclass(cls, exceptions.RRPArmError)
    }
    assert set(classes) == set(examples)
    for name, cls in classes.items():
        error = cls(*examples[name])
        error.add_note("a note")
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is cls and str(copy) == str(error), name
        assert vars(copy) == vars(error) and copy.args == error.args, name
    storage = pickle.loads(pickle.dumps(exceptions.OutputError("out", "full", storage=True)))
    assert storage.storage is True and str(storage) == "cannot write out: full"


def test_a_copied_report_takes_a_run_and_an_edit_is_refused_in_one_line(
    report_dir, tmp_path, capsys
):
    import subprocess

    copy = tmp_path / "copy"
    subprocess.run(["cp", "-a", str(report_dir), str(copy)], check=True)
    (copy / "my_notes.txt").write_text("mine")
    (copy / "sweep" / "mine.csv").write_text("mine too")
    argv = ["run", "nominal", "--tables-only", "--out", str(copy), "--force"]
    assert main(argv) == 0
    capsys.readouterr()
    assert (copy / "my_notes.txt").read_text() == "mine"
    assert (copy / "sweep" / "mine.csv").read_text() == "mine too"
    assert not (copy / "report.md").exists()  # the report's outputs went whole, as they were its
    (copy / "summary.json").write_text("edited by hand")
    assert main(argv) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"rrp-arm: error: cannot write {copy / 'summary.json'}: {output._NOT_OURS}"
    ]
    assert (copy / "summary.json").read_text() == "edited by hand"
