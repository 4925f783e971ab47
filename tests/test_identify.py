"""Identification: the payload from the planned motion, with and without noise; bad files."""

import csv
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import in_process

from rrp_arm.arm.model import load_arm, with_payload
from rrp_arm.exceptions import DataError, NonFiniteError, ShapeError
from rrp_arm.io.report import noise_table
from rrp_arm.study.config import RunConfig
from rrp_arm.study.identify import Recording, identify, identify_payload
from rrp_arm.study.recorded import MAX_BYTES, MAX_ROWS
from rrp_arm.study.scenarios import prepare
from rrp_arm.study.schema import IdentifyConfig
from rrp_arm.study.sweep import NOISE_COLUMNS, noise_study

M_TRUE = 0.6
DOCS = Path(__file__).resolve().parent.parent / "docs"


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def plan_efforts(setup):
    """τ of the planned motion carrying M_TRUE, from Pinocchio's inverse dynamics."""
    s = setup.samples
    arm = with_payload(setup.arm, M_TRUE)
    data = arm.model.createData()
    return np.array([pin.rnea(arm.model, data, s.q[k], s.qd[k], s.qdd[k]) for k in range(len(s.t))])


def test_noise_free_the_payload_is_recovered(setup, plan_efforts):
    s = setup.samples
    result = identify(setup.arm, Recording(s.t, s.q, plan_efforts), IdentifyConfig())
    assert abs(result.M - M_TRUE) <= 1e-6 * M_TRUE  # the issue asks for 0.1 %
    assert result.rank == 12 and result.condition_number < 1e3
    assert "m_theta1" in result.unidentifiable  # joint 1's own mass never moves anything
    exact = identify(setup.arm, Recording(s.t, s.q, plan_efforts, s.qd, s.qdd), IdentifyConfig())
    assert exact.differentiation == "recorded"
    assert abs(exact.M - M_TRUE) <= 1e-12
    assert max(exact.rms_residual) <= 1e-12


def test_with_noise_within_2_percent_and_the_error_bar_covers_the_truth(setup, plan_efforts):
    s, config = setup.samples, IdentifyConfig()
    errors, covered = [], 0
    for seed in range(50):
        rng = np.random.default_rng(seed)
        q = s.q + rng.normal(0.0, 1e-5, s.q.shape)  # [rad, rad, m]
        tau = plan_efforts + rng.normal(0.0, 0.01, plan_efforts.shape)  # [N·m, N·m, N]
        M, stderr = identify_payload(setup.arm, Recording(s.t, q, tau), config)
        errors.append(abs(M - M_TRUE) / M_TRUE)
        covered += abs(M - M_TRUE) <= 2.0 * stderr
        if seed == 0:  # the payload alone is identify's, to the bit
            result = identify(setup.arm, Recording(s.t, q, tau), config)
            assert (result.M, result.M_stderr) == (M, stderr)
    assert max(errors) <= 0.02
    assert covered >= 45  # 2σ covers the truth in at least 90 % of the trials


def test_uneven_samples_go_through_a_smoothing_spline(setup, plan_efforts):
    s = setup.samples
    # 500 of the 2001 samples: SciPy's cross-validation of the spline loops in Python.
    keep = np.sort(np.random.default_rng(3).choice(len(s.t), 500, replace=False))
    rec = Recording(s.t[keep], s.q[keep], plan_efforts[keep])
    result = identify(setup.arm, rec, IdentifyConfig())
    assert result.differentiation == "smoothing spline, lambda by generalised cross-validation"
    assert abs(result.M - M_TRUE) <= 1e-3 * M_TRUE
    rng = np.random.default_rng(4)  # and with noise: the smoothing is chosen, not skipped
    noisy = Recording(rec.t, rec.q + rng.normal(0.0, 1e-5, rec.q.shape),
                      rec.tau + rng.normal(0.0, 0.01, rec.tau.shape))  # fmt: skip
    assert abs(identify(setup.arm, noisy).M - M_TRUE) <= 0.02 * M_TRUE


def _write_csv(path, columns, table):
    lines = (",".join(repr(float(x)) for x in row) for row in table)
    path.write_text(",".join(columns) + "\n" + "\n".join(lines) + "\n")


def test_the_command_reads_a_csv_and_a_run_folder(setup, plan_efforts, tmp_path, capsys):
    s = setup.samples
    csv_file = tmp_path / "log.csv"
    table = np.column_stack([s.t, s.q, plan_efforts])
    _write_csv(csv_file, ["t", "q1", "q2", "q3", "tau1", "tau2", "tau3"], table)
    code, out, err = in_process(capsys, ["identify", str(csv_file), "--json"])
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) >= {"M", "base_parameters", "rank", "condition_number", "rms_residual"}
    assert doc["M"]["value"] == pytest.approx(M_TRUE, rel=1e-6) and doc["rank"] == 12
    assert len(doc["rms_residual"]) == 3
    friction = doc["friction"]  # the plan's arm has none: both come back as zero
    for kind in ("coulomb", "viscous"):
        assert len(friction[kind]["value"]) == len(friction[kind]["stderr"]) == 3
        np.testing.assert_allclose(friction[kind]["value"], 0.0, atol=1e-5)
    assert doc["base_parameters"]["m_d3"]["unit"] == "kg" and doc["implausible"] == []
    run = tmp_path / "run"
    # The arm lands on θ2's stop at 0.629 s, then on d3's: the samples from a window before the
    # first contact on are left out (the stops' efforts are not in the log).
    argv = ["run", "heavy-payload", "--controller", "open-loop", "--tables-only", "--out", str(run)]
    assert in_process(capsys, argv)[0] == 0
    code, out, _ = in_process(capsys, ["identify", str(run / "heavy-payload" / "open-loop")])
    assert code == 0
    assert out.startswith("payload M = 0.6 kg")  # the simulated payload, not the nominal one
    assert "(580 samples;" in out  # 0.025 s to 0.604 s
    assert "rank 12 of 30" in out and "not seen by this motion: m_theta1" in out


HEADER = "t,q1,q2,q3,tau1,tau2,tau3"


def _rows(n, t=lambda k: 0.001 * k):
    return "\n".join(f"{t(k)!r},0.1,0.2,0.1,0.0,1.0,5.0" for k in range(n))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,q1,q2,tau1\n0,0,0,0\n", "missing column(s) q3, tau2, tau3: expected a header with t,"),
        (f"{HEADER}\n{_rows(200)}\n0.2,nan,0.2,0.1,0,1,5\n", "row 202, column q1: nan: expected a"),
        (f"{HEADER}\n{_rows(3)}\n0.003,x,0.2,0.1,0,1,5\n", "row 5, column q1: 'x' is not a number"),
        (f"{HEADER}\n{_rows(20)}\n", "20 samples: expected at least 101"),
        (f"{HEADER}\n{_rows(300, lambda k: 0.001 * (k % 150))}\n", "t does not increase at row"),
        (f"{HEADER},dq1\n0,0,0,0,0,0,0,0\n", "columns dq1 without the others: expected dq1, dq2"),
        (f"{HEADER}\n0.0,0.1\n", "row 2 has no q2 value"),
        ("", "missing column(s) t, q1"),
        (
            "t;q1;q2;q3;tau1;tau2;tau3\n0;0;0;0;0;0;0\n",
            "'t;q1;q2;q3;tau1;tau2;tau3': expected comma-",
        ),
        (f"{HEADER},theta1\n", "column(s) q1 more than once (a joint's name counts as its number)"),
        (
            f"{HEADER},a,b,c,d,e,f,a,b,c,d,e,f\n",
            "column(s) a, b, c, d, e and 1 more more than once",
        ),
        (
            f"{HEADER}\n{_rows(3)}\n0.003,0.1,0.2,1e10,0,1,5\n",
            "bad.csv: row 5, column q3: 1e10: exp",
        ),
        (
            f"{HEADER}\n{_rows(200, float)}\n",
            "bad.csv: time steps from 1 s, median 1 s, over 199 s",
        ),
    ],
)
def test_bad_recordings_exit_2_with_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    code, out, err = in_process(capsys, ["identify", str(path)])
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and message in err, err


def test_a_folder_without_a_run_and_a_binary_file_are_refused(tmp_path, capsys):
    code, _, err = in_process(capsys, ["identify", str(tmp_path)])
    assert code == 2 and err.count("\n") == 1
    assert "no simulation.csv or efforts.csv in it: expected a run folder" in err
    (tmp_path / "simulation.csv").write_text("t,q1\n")
    code, _, err = in_process(capsys, ["identify", str(tmp_path)])
    assert code == 2 and "no efforts.csv in it" in err
    blob = tmp_path / "blob.csv"
    blob.write_bytes(b"\xff\xfe\x00\x01" * 100)
    code, _, err = in_process(capsys, ["identify", str(blob)])
    assert code == 2 and "not UTF-8 text: expected a CSV file" in err


def test_the_api_refuses_bad_recordings_with_rrp_arm_errors(setup, plan_efforts):
    s, config = setup.samples, IdentifyConfig()
    with pytest.raises(ShapeError, match="tau"):
        Recording(s.t, s.q, plan_efforts[:, :2])
    with pytest.raises(NonFiniteError, match="q"):
        Recording(s.t, np.where(s.q > 0.3, np.nan, s.q), plan_efforts)
    with pytest.raises(DataError, match="t does not increase"):
        Recording(s.t[::-1], s.q, plan_efforts)
    with pytest.raises(DataError, match="20 samples: expected at least 101"):
        identify(setup.arm, Recording(s.t[:20], s.q[:20], plan_efforts[:20]), config)
    with pytest.raises(DataError, match=r"efforts up to 1e\+308: expected at most 1e\+06"):
        Recording(s.t, s.q, np.full_like(plan_efforts, 1e308))
    with pytest.raises(DataError, match="q3 = 1e\\+10: expected at most 1000 rad or m"):
        Recording(s.t, np.where(np.arange(3) == 2, 1e10, s.q), plan_efforts)
    with pytest.raises(DataError, match="expected steps of at least 1e-07 s"):
        Recording(s.t * 1e-300, s.q, plan_efforts)
    with pytest.raises(DataError, match="q: expected an array of real numbers"):
        Recording(s.t, s.q + 1j, plan_efforts)
    motionless = np.tile(s.q[0], (len(s.t), 1))
    with pytest.raises(DataError, match="does not move the payload"):
        identify(load_arm(gravity=0.0), Recording(s.t, motionless, np.zeros_like(plan_efforts)))


def test_a_negative_payload_is_flagged(setup, plan_efforts, recwarn):
    # Efforts of zero: the links' own weight unexplained, the fit goes negative.
    s = setup.samples
    with pytest.warns(UserWarning, match=r"payload estimate M = -[0-9.]+ kg is negative"):
        result = identify(setup.arm, Recording(s.t, s.q, np.zeros_like(plan_efforts)))
    assert result.M < 0
    recwarn.clear()
    identify(setup.arm, Recording(s.t, s.q, plan_efforts))
    assert not [w for w in recwarn if "negative" in str(w.message)]


def test_the_noise_study_is_computed_in_study_and_its_rows_are_read_only(setup, plan_efforts):
    study = noise_study(setup, sigmas=(1e-5,), trials=1)
    assert (study.M, study.trials, study.rows.shape) == (M_TRUE, 1, (1, len(NOISE_COLUMNS)))
    assert not study.rows.flags.writeable
    # Its one trial, made by hand: the plan's inverse dynamics carrying M, the seeded noise.
    rng = np.random.default_rng([0, 0])
    q = setup.samples.q + rng.normal(0.0, 1e-5, setup.samples.q.shape)
    tau = plan_efforts + rng.normal(0.0, 1e3 * 1e-5, plan_efforts.shape)
    rec = Recording(setup.samples.t, q, tau)
    M, stderr = identify_payload(setup.arm, rec, setup.config.identify)
    error = abs(M - M_TRUE) / M_TRUE
    covered = float(abs(M - M_TRUE) <= 2.0 * stderr)
    assert study.rows.tolist() == [[1e-5, 0.01, error, error, stderr / M_TRUE, covered]]


def test_the_reports_noise_study_is_one_document_that_the_docs_render(report_dir):
    # noise.csv and identify/summary.json hold the same numbers; the docs' table is rendered
    # from the document (scripts/update_docs.py reads no CSV).
    document = json.loads((report_dir / "identify" / "summary.json").read_text())
    assert (document["M"], document["trials"]) == (M_TRUE, 10)
    with (report_dir / "identify" / "noise.csv").open() as fh:
        header, *rows = list(csv.reader(fh))
    assert tuple(header) == NOISE_COLUMNS
    levels = [dict(zip(NOISE_COLUMNS, map(float, row), strict=True)) for row in rows]
    assert levels == document["levels"]
    assert [level["sigma_q"] for level in levels] == [1e-7, 1e-6, 1e-5, 1e-4]
    assert "\n".join(noise_table(document)) in (DOCS / "adaptive.md").read_text(encoding="utf-8")


def test_the_size_limit_holds_the_documented_million_rows():
    # A row of all thirteen columns (t, q, τ, q̇, q̈), each value printed at full precision.
    row = ",".join([repr(-1.2345678901234567e-100)] * 13) + "\n"
    assert MAX_ROWS == 1_000_000 and MAX_BYTES >= MAX_ROWS * len(row.encode())


def test_a_header_of_200007_columns_is_read_in_linear_time(tmp_path, capsys):
    # Counting names, not list.count per name: 200,007 columns took over 300 s when quadratic.
    path = tmp_path / "wide.csv"
    path.write_text(f"{HEADER},{','.join(f'x{k}' for k in range(200_000))}\n0,0,0,0,0,0,0\n")
    code, _, err = in_process(capsys, ["identify", str(path)])
    assert code == 2 and "1 samples: expected at least 101" in err


def test_a_log_of_bounces_off_the_stops_identifies_the_payload(capsys, tmp_path):
    # Restitution 0.5: the arm bounces off its stops and never samples them; the samples around
    # each velocity jump are left out, not fitted (they gave M = -0.58 kg).
    (tmp_path / "bouncy.toml").write_text("[sim]\nrestitution = 0.5\n")
    run = tmp_path / "run"
    argv = ["run", "perturbed-start", "--tables-only", "--out", str(run)]
    assert in_process(capsys, [*argv, "--config", str(tmp_path / "bouncy.toml")])[0] == 0
    code, out, _ = in_process(capsys, ["identify", str(run / "perturbed-start" / "open-loop")])
    assert code == 0
    assert abs(float(out.split()[3]) - 0.5) < 1e-3
