"""``stylecomp batch`` and :mod:`stylecomp.batch` in-process: outputs, failures, re-runs, plans.

The jobs here run one after another in the test's process (``--workers 0``, ``client=None``),
on the bundled samples and, where present, the shared Bandai-Namco walks; the Dask cluster
is exercised in test_batch_cluster.py.
"""

from __future__ import annotations

import csv
import json
import os

import pytest
from batch_support import SAMPLES, damaged_copy

from stylecomp.batch import job_settings, run_batch, style_jobs, write_batch_report
from stylecomp.batch.jobs import Job, check_jobs
from stylecomp.cli import main
from stylecomp.core.errors import StylecompError
from stylecomp.io.bvh import load_motion

WALK, SNEAK, RUN, OLD = (SAMPLES / f"{n}.bvh" for n in ("walk", "sneak", "run", "oldwalk"))


def _batch(*args) -> int:
    return main(["batch", *map(str, args), "--workers", "0"])


def test_outputs_are_what_transfer_writes(tmp_path, capsys):
    out = tmp_path / "out"
    assert _batch("--style", SNEAK, WALK, RUN, "--amount", "0.7", "-o", out) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("[1/2] ok") and lines[-1].startswith("2 ok, 0 failed, 0 skipped")
    for base in (WALK, RUN):
        single = tmp_path / f"{base.stem}.bvh"
        assert main(["transfer", str(base), str(SNEAK), "-o", str(single), "--amount", "0.7"]) == 0
        written = out / f"{base.stem}__sneak.bvh"
        assert written.read_bytes() == single.read_bytes()
        report = json.loads(written.with_suffix(".json").read_text())
        assert report["settings"]["amount"] == 0.7
        assert report["files"] == {"base": str(base), "style": str(SNEAK), "output": str(written)}
        assert len(report["batch"]["hash"]) == 64 and report["batch"]["worker"] == "local"


def test_the_batch_report_has_every_job_and_its_figures(tmp_path, capsys):
    out = tmp_path / "out"
    assert _batch("--style", SNEAK, WALK, RUN, "-o", out) == 0
    data = json.loads((out / "batch-report.json").read_text())
    assert [j["base"] for j in data["jobs"]] == [str(WALK), str(RUN)]
    assert data["counts"] == {"ok": 2, "failed": 0, "skipped": 0}
    with open(out / "batch-report.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["output"] for r in rows] == [str(out / "walk__sneak.bvh"), str(out / "run__sneak.bvh")]
    for row, job in zip(rows, data["jobs"]):
        assert row["status"] == "ok" and row["worker"] == "local" and float(row["seconds"]) > 0
        # A sneak's style brings the walk's posture closer to the sneak's.
        assert float(row["posture_after"]) < 0.5 * float(row["posture_before"])
        assert row["worst_joint"] and float(row["worst_joint_bend"]) > 0
        assert float(row["skating_ratio"]) > 0 and float(row["jerk_ratio"]) > 0
        assert job["worst_joint"] == row["worst_joint"]


def test_a_damaged_file_fails_alone_with_its_reason(tmp_path, capsys):
    bad = damaged_copy(WALK, tmp_path / "damaged.bvh")
    out = tmp_path / "out"
    assert _batch("--style", SNEAK, WALK, bad, tmp_path / "missing.bvh", RUN, "-o", out) == 1
    rows = {r["base"]: r for r in csv.DictReader((out / "batch-report.csv").read_text().splitlines())}
    assert rows[str(WALK)]["status"] == rows[str(RUN)]["status"] == "ok"
    assert rows[str(bad)]["status"] == "failed"
    assert rows[str(bad)]["message"].startswith(f"{bad}:")  # names the file and its line
    assert "frame" in rows[str(bad)]["message"].lower()
    assert (
        rows[str(tmp_path / "missing.bvh")]["message"]
        == f"{tmp_path / 'missing.bvh'}: No such file or directory"
    )
    assert not (out / "damaged__sneak.bvh").exists() and (out / "run__sneak.bvh").exists()
    assert "[2/4] failed  damaged__sneak.bvh" in capsys.readouterr().out


def test_a_rerun_skips_what_is_up_to_date_and_redoes_what_changed(tmp_path, capsys):
    base = tmp_path / "walk.bvh"
    base.write_bytes(WALK.read_bytes())
    out = tmp_path / "out"
    assert _batch("--style", SNEAK, base, RUN, "-o", out) == 0
    first = (out / "run__sneak.bvh").stat().st_mtime_ns
    capsys.readouterr()
    assert _batch("--style", SNEAK, base, RUN, "-o", out) == 0
    assert "0 ok, 0 failed, 2 skipped" in capsys.readouterr().out
    assert (out / "run__sneak.bvh").stat().st_mtime_ns == first
    data = json.loads((out / "batch-report.json").read_text())
    assert data["jobs"][0]["posture_after"] is not None  # a skipped job keeps its figures
    # A changed input, a changed setting, a deleted output: only those jobs are redone.
    base.write_bytes(RUN.read_bytes())
    assert _batch("--style", SNEAK, base, RUN, "-o", out) == 0
    assert "1 ok, 0 failed, 1 skipped" in capsys.readouterr().out
    (out / "walk__sneak.bvh").unlink()
    assert _batch("--style", SNEAK, base, RUN, "-o", out) == 0
    assert "1 ok, 0 failed, 1 skipped" in capsys.readouterr().out
    assert _batch("--style", SNEAK, base, RUN, "-o", out, "--amount", "0.5") == 0
    assert "2 ok, 0 failed, 0 skipped" in capsys.readouterr().out
    assert _batch("--style", SNEAK, base, RUN, "-o", out, "--amount", "0.5", "--force") == 0
    assert "2 ok, 0 failed, 0 skipped" in capsys.readouterr().out


def test_a_plan_overrides_settings_per_job(tmp_path, capsys):
    (tmp_path / "clips").mkdir()
    for p in (WALK, SNEAK, OLD):
        (tmp_path / "clips" / p.name).write_bytes(p.read_bytes())
    plan = tmp_path / "plan.csv"
    plan.write_text(
        "base,style,output,amount,components,mask,keep-feet,cutoff,representation\n"
        "clips/walk.bvh,clips/sneak.bvh,,,,,,,\n"
        "# a comment line\n"
        "clips/walk.bvh,clips/oldwalk.bvh,old/walk_old.bvh,0.5,0,upper,no,none,quaternions\n"
        "\n"
        "clips/sneak.bvh,clips/walk.bvh,,1.5,,,,4,\n"
    )
    out = tmp_path / "out"
    assert main(["batch", "--plan", str(plan), "-o", str(out), "--workers", "0", "--amount", "0.8"]) == 0
    first = json.loads((out / "walk__sneak.json").read_text())["settings"]
    assert first["amount"] == 0.8 and first["mask"] is None and first["keep_feet"] is True
    second = json.loads((out / "old" / "walk_old.json").read_text())["settings"]
    assert second["amount"] == 0.5 and second["components"] == [0] and second["mask"] == ["upper"]
    assert second["keep_feet"] is False and second["cutoff_hz"] is None
    third = json.loads((out / "sneak__walk.json").read_text())["settings"]
    assert third["amount"] == 1.5 and third["cutoff_hz"] == 4.0
    assert load_motion(out / "old" / "walk_old.bvh").num_frames == load_motion(WALK).num_frames
    data = json.loads((out / "batch-report.json").read_text())
    assert [j["where"] for j in data["jobs"]] == [f"{plan}:2", f"{plan}:4", f"{plan}:6"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("base,style,amont\na.bvh,b.bvh,1\n", "plan.csv:1: unknown column 'amont'"),
        ("base,amount\na.bvh,1\n", "plan.csv:1: the plan needs the column(s) style"),
        ("base,style,amount\na.bvh,b.bvh,lots\n", "plan.csv:2: amount expects a number"),
        ("base,style,keep_feet\na.bvh,b.bvh,maybe\n", "plan.csv:2: keep_feet expects yes or no"),
        ("base,style,k\na.bvh,b.bvh,0\n", "plan.csv:2: k must be a whole number from 1 to 64"),
        ("base,style\na.bvh,b.bvh,c\n", "plan.csv:2: 3 cells, the header has 2"),
        ("base,style,output\na.bvh,b.bvh,x.txt\n", "must end in .bvh"),
        ("", "the plan is empty"),
    ],
)
def test_a_bad_plan_is_one_line_and_nothing_runs(tmp_path, capsys, text, message):
    plan = tmp_path / "plan.csv"
    plan.write_text(text)
    out = tmp_path / "out"
    assert main(["batch", "--plan", str(plan), "-o", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not out.exists()


def test_bad_usage_exits_2(tmp_path, capsys):
    out = tmp_path / "out"
    assert _batch(WALK, "-o", out) == 2  # no style
    assert _batch("--style", SNEAK, "-o", out) == 2  # no base
    assert _batch("--style", SNEAK, WALK, "--plan", tmp_path / "p.csv", "-o", out) == 2
    assert _batch("--style", SNEAK, WALK, "-o", out, "--cutoff", "-1") == 2
    assert _batch("--style", SNEAK, WALK, "-o", out, "--variance", "2") == 2
    assert _batch("--style", SNEAK, WALK, "-o", SAMPLES / "walk.bvh") == 2  # --out is a file
    # Two jobs writing one file, an output over an input: refused before any work.
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "walk.bvh").write_bytes(RUN.read_bytes())
    assert _batch("--style", SNEAK, WALK, tmp_path / "other" / "walk.bvh", "-o", out) == 2
    assert "two jobs would write" in capsys.readouterr().err
    assert main(["batch", "--style", str(SNEAK), str(WALK), "-o", str(out), "--workers", "-1"]) == 2
    with pytest.raises(SystemExit) as exit_:
        main(
            ["batch", "--style", str(SNEAK), str(WALK), "-o", str(out), "--workers", "2", "--scheduler", "x"]
        )
    assert exit_.value.code == 2
    assert not out.exists()


def test_check_jobs_refuses_an_output_over_an_input(tmp_path):
    inputs = tmp_path / "clips"
    inputs.mkdir()
    (inputs / "walk__sneak.bvh").write_bytes(WALK.read_bytes())
    jobs = [
        Job(inputs / "walk__sneak.bvh", SNEAK, tmp_path / "x.bvh"),
        Job(WALK, SNEAK, inputs / "walk__sneak.bvh"),
    ]
    with pytest.raises(StylecompError, match="refusing to overwrite the input"):
        check_jobs(jobs)


def test_settings_are_canonical_so_the_hash_is_stable():
    assert job_settings(cutoff="6") == job_settings(cutoff=6) == job_settings()
    assert job_settings(components="0,2")["components"] == [0, 2]
    assert job_settings(feet="no") == job_settings(keep_feet=False)
    with_variance = job_settings(variance=0.9)
    assert with_variance["k"] is None and job_settings(with_variance, k=3)["variance"] is None
    with pytest.raises(StylecompError, match="unknown setting"):
        job_settings(amout=1)


def test_exact_k_keeps_the_jobs_k():
    from stylecomp.batch.settings import decomposition_kwargs

    assert job_settings()["exact_k"] is False and decomposition_kwargs(job_settings())["grow"] is True
    exact = job_settings(**{"exact-k": "yes"})
    assert exact == job_settings(exact_k=True) and decomposition_kwargs(exact)["grow"] is False
    with pytest.raises(StylecompError, match="exact_k expects yes or no"):
        job_settings(exact_k="perhaps")


def test_the_api_reads_each_input_once_and_writes_atomically(tmp_path, monkeypatch):
    import builtins

    opened: list[str] = []
    real_open = builtins.open

    def counting_open(file, mode="r", *args, **kwargs):
        if "b" in mode and "r" in mode and str(file).endswith(".bvh"):
            opened.append(os.path.basename(file))
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", counting_open)
    jobs = style_jobs(SNEAK, [WALK, RUN, OLD], tmp_path, job_settings(keep_feet=False))
    seen = []
    result = run_batch(jobs, progress=lambda entry, counts: seen.append((entry.status, counts["done"])))
    assert sorted(opened) == ["oldwalk.bvh", "run.bvh", "sneak.bvh", "walk.bvh"]
    assert seen == [("ok", 1), ("ok", 2), ("ok", 3)] and result.exit_status == 0
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]  # no temporary left
    json_path, csv_path = write_batch_report(result, tmp_path)
    assert json.loads(json_path.read_text())["jobs"][2]["output"] == str(tmp_path / "oldwalk__sneak.bvh")


def test_the_shared_bandai_walks(mocap_dir, tmp_path):
    """Every shared Bandai-Namco walk given the old walk's style: all ok, all closer to it."""
    walks = sorted(p for p in mocap_dir.glob("bandai1_walk_*.bvh") if "old" not in p.name)
    style = mocap_dir / "bandai1_walk_old_001.bvh"
    if not walks or not style.exists():
        pytest.skip("the Bandai-Namco walks are absent")
    result = run_batch(style_jobs(style, walks, tmp_path))
    assert result.counts == {"ok": len(walks), "failed": 0, "skipped": 0}
    for entry in result.entries:
        figures = entry.headline
        assert figures["posture_after"] < figures["posture_before"], entry.job.base.name
        assert figures["bone_error"] < 1e-6
        assert load_motion(entry.job.output).num_frames == load_motion(entry.job.base).num_frames


class _Terminal:
    def __init__(self) -> None:
        self.text = ""

    def isatty(self) -> bool:
        return True

    def write(self, text: str) -> None:
        self.text += text

    def flush(self) -> None:
        pass


def test_progress_is_a_bar_on_a_terminal_and_silent_when_quiet(tmp_path):
    from stylecomp.commands.batch import Progress

    jobs = style_jobs(SNEAK, [WALK, tmp_path / "missing.bvh", RUN], tmp_path)
    terminal, out = _Terminal(), _Terminal()
    result = run_batch(jobs, progress=Progress(3, stream=terminal, out=out))
    assert out.text == ""
    assert "stylecomp: failed: " + str(tmp_path / "missing.bvh") in terminal.text
    last = terminal.text.rsplit("\r", 1)[-1]
    assert last.startswith("[" + "#" * 24 + "] 3/3 done: 2 ok, 1 failed, 0 skipped")
    assert "left" in terminal.text  # the time left, while jobs remained
    quiet_err, quiet_out = _Terminal(), _Terminal()
    shown = Progress(3, quiet=True, stream=quiet_err, out=quiet_out)
    result = run_batch(jobs, progress=shown, force=True)
    shown.close(result, tmp_path / "batch-report.csv")
    assert quiet_out.text == "" and quiet_err.text.count("\n") == 1 and "missing.bvh" in quiet_err.text
