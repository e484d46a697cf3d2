"""Sweeps through ``hydra/launcher=slurm`` on a real single-node Slurm cluster started by
``scripts/slurm-local.sh``: the jobs run as Slurm array tasks, give the same metrics as the
basic launcher, are skipped when done, and a job cancelled mid-run is redone by the next
submission. Skipped when Slurm cannot be started here (not root, no slurm-wlm or munge)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "slurm-local.sh"
BIN = Path(sys.executable).parent
CODE_VERSION = "0.1.0+slurm-test"  # pinned: it also shows the environment reaches the jobs
SWEEP = ["+experiment=smoke", "name=pair", "tracker=none", "method=independent,ours"]
JOBS = ["method=independent,tracker=none", "method=ours,tracker=none"]
ON_SLURM = ["hydra/launcher=slurm", "hydra.launcher.partition=debug",
            "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
            "hydra.launcher.timeout_min=10"]
LONG = "method.joint.iterations=30"  # a job that runs long enough to be cancelled mid-run


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """SLURM_CONF of a cluster that lives for this module; stopped (jobs and daemons) after."""
    folder = tmp_path_factory.mktemp("slurm")
    try:
        started = subprocess.run(["bash", str(SCRIPT), "start", str(folder)],
                                 capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        started = subprocess.CompletedProcess([], 1, "", str(err))
    if started.returncode != 0:
        subprocess.run(["bash", str(SCRIPT), "stop", str(folder)], capture_output=True,
                       timeout=120)
        reason = (started.stderr.strip().splitlines() or ["no reason given"])[-1]
        pytest.skip(f"Slurm cannot be started here: {reason}")
    assert started.stdout.strip() == f"export SLURM_CONF={folder / 'slurm.conf'}"
    yield folder / "slurm.conf"
    stopped = subprocess.run(["bash", str(SCRIPT), "stop", str(folder)], capture_output=True,
                             text=True, timeout=120)
    assert stopped.returncode == 0, stopped.stderr
    for name in ("munged", "slurmctld", "slurmd"):
        assert not (folder / "run" / f"{name}.pid").exists()


@pytest.fixture(scope="module")
def suite(tmp_path_factory, body_model):
    """One scene with people and objects (what recon-synth --kind mixed --count 1 writes)."""
    from recon.data.generate import generate_suite
    from recon.objects import load_library

    out = tmp_path_factory.mktemp("suite")
    generate_suite(out, 0, 1, "mixed", body_model, load_library())
    return out


def environment(cluster: Path, cache: Path) -> dict[str, str]:
    return {**os.environ, "SLURM_CONF": str(cluster), "RECON_CACHE_DIR": str(cache),
            "RECON_CODE_VERSION": CODE_VERSION}


def recon_run(overrides: list[str], cwd: Path, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "recon-run"), "-m", *overrides], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def jobs_of(sweep: Path) -> dict[str, dict]:
    return {p.parent.name: json.loads(p.read_text()) for p in sweep.glob("*/status.json")}


def slurm_id(job: Path) -> str:
    """The Slurm array task (``<job>_<index>``) that last ran this job folder."""
    return str(yaml.safe_load((job / ".hydra" / "hydra.yaml").read_text())["hydra"]["job"]["id"])


def slurm_log(sweep: Path, job: Path) -> str:
    task = slurm_id(job)
    return (sweep / ".submitit" / task / f"{task}_0_log.out").read_text()


def final_state(task: str, env: dict) -> str:
    """The Slurm state of an array task once it has ended (it may still be tidying up when
    the launcher has its result)."""
    deadline = time.monotonic() + 60
    while True:
        done = subprocess.run(["squeue", "--noheader", "--states=all", "--array",
                               "--format=%T", f"--jobs={task}"], capture_output=True,
                              text=True, env=env, timeout=60)
        state = done.stdout.strip()
        if state not in ("PENDING", "RUNNING", "COMPLETING") or time.monotonic() > deadline:
            return state
        time.sleep(0.2)


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory, cluster, suite):
    """The same 2-job sweep through the basic launcher and through Slurm, each timed."""
    runs = {}
    for launcher, extra in (("basic", []), ("slurm", ON_SLURM)):
        work = tmp_path_factory.mktemp(launcher)
        env = environment(cluster, work / "cache")
        start = time.perf_counter()
        done = recon_run([f"data.root={suite}", *SWEEP, *extra], work, env)
        seconds = time.perf_counter() - start
        assert done.returncode == 0, done.stdout + done.stderr
        runs[launcher] = (work, env, done, seconds)
    print(f"\n2-job sweep, 1 scene: basic launcher {runs['basic'][3]:.1f} s, "
          f"Slurm (2 array tasks, 1 CPU each) {runs['slurm'][3]:.1f} s")
    return runs


def test_a_sweep_on_slurm_runs_as_array_tasks_with_the_basic_launchers_metrics(sweeps):
    basic, slurm = (sweeps[kind][0] / "multirun" / "pair" for kind in ("basic", "slurm"))
    env, done = sweeps["slurm"][1], sweeps["slurm"][2]
    assert sorted(jobs_of(basic)) == sorted(jobs_of(slurm)) == JOBS
    for name, status in jobs_of(slurm).items():
        assert status["status"] == "ok", status
        assert status["code_version"] == CODE_VERSION  # the submitter's environment came along
        task = slurm_id(slurm / name)
        assert final_state(task, env) == "COMPLETED"
        assert "Job completed successfully" in slurm_log(slurm, slurm / name)
        assert (slurm / name / "metrics.csv").read_text() == \
            (basic / name / "metrics.csv").read_text()
    assert len({slurm_id(slurm / name).split("_")[0] for name in JOBS}) == 1  # one array
    outcomes = [(slurm / name / "metrics.csv").read_text() for name in JOBS]
    assert outcomes[0] != outcomes[1]  # the two jobs really differ
    assert any((sweeps["slurm"][0] / "cache").iterdir())  # RECON_CACHE_DIR reached the jobs
    log = done.stdout + done.stderr
    assert "Bypassing sacct error" not in log
    assert log.count("job states come from squeue") == 1


def test_submitting_the_finished_sweep_again_skips_both_jobs(sweeps, suite):
    work, env, _, _ = sweeps["slurm"]
    sweep = work / "multirun" / "pair"
    before = jobs_of(sweep)
    first_ids = {name: slurm_id(sweep / name) for name in JOBS}
    again = recon_run([f"data.root={suite}", *SWEEP, *ON_SLURM], work, env)
    assert again.returncode == 0, again.stdout + again.stderr
    assert jobs_of(sweep) == before  # untouched: same start times, same everything
    for name in JOBS:
        assert slurm_id(sweep / name) != first_ids[name]  # a new Slurm task looked at it
        assert "skipped" in slurm_log(sweep, sweep / name)


def test_a_job_cancelled_mid_run_is_redone_by_the_next_submission(tmp_path, cluster, suite,
                                                                   sweeps):
    env = environment(cluster, sweeps["slurm"][0] / "cache")  # the shared cache
    overrides = [f"data.root={suite}", *SWEEP[:3], "ablation=full", LONG, *ON_SLURM]
    job = tmp_path / "multirun" / "pair" / f"ablation=full,{LONG},tracker=none"
    launcher = subprocess.Popen([str(BIN / "recon-run"), "-m", *overrides], cwd=tmp_path,
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while (jobs_of(job.parent).get(job.name, {}).get("status") != "running"
               and time.monotonic() < deadline and launcher.poll() is None):
            time.sleep(0.1)
        assert jobs_of(job.parent)[job.name]["status"] == "running"
        task = slurm_id(job)
        subprocess.run(["scancel", task], env=env, check=True, timeout=60)
        out, _ = launcher.communicate(timeout=180)
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)
            launcher.wait()
    assert launcher.returncode != 0  # the sweep reports the job that did not finish
    assert f"Job {task}" in out and "state: CANCELLED" in out
    assert final_state(task, env) == "CANCELLED"
    killed = jobs_of(job.parent)[job.name]
    assert killed["status"] == "running" and not killed["scenes"]  # stopped mid-run
    assert not (job / "metrics.csv").exists()

    again = recon_run(overrides, tmp_path, env)
    assert again.returncode == 0, again.stdout + again.stderr
    redone = jobs_of(job.parent)[job.name]
    assert redone["status"] == "ok" and redone["run_key"] == killed["run_key"]
    assert redone["started"] > killed["started"]
    assert (job / "metrics.csv").is_file()
    assert "Bypassing sacct error" not in out + again.stdout + again.stderr
    print(f"\nthe redone job took {redone['seconds']:.1f} s")


def test_without_accounting_states_come_from_squeue_and_unlisted_jobs_count_as_ended():
    from recon.harness.slurm_queue import ENDED, make_watcher

    watcher = make_watcher()
    watcher.from_queue = True  # as decided for a cluster with accounting_storage/none
    for job_id in ("41_0", "41_1", "42_0", "40_3"):
        watcher.register_job(job_id)
    info = watcher.read_info(b"41_0|COMPLETED|node1\n41_1|CANCELLED|node1\n42_[0-1]|PENDING|\n")
    assert info["41_0"]["State"] == "COMPLETED" and info["41_1"]["State"] == "CANCELLED"
    assert info["42_0"]["State"] == info["42_1"]["State"] == "PENDING"  # a pending array
    assert info["40_3"]["State"] == ENDED  # no longer known to the controller: it has ended
    watcher._info_dict.update(info)
    assert watcher.is_done("40_3", mode="cache") and watcher.is_done("41_1", mode="cache")
    assert not watcher.is_done("42_0", mode="cache")
    command = watcher._make_command()
    assert command[0] == "squeue" and "--states=all" in command


def test_with_accounting_the_watcher_is_submitits_own():
    from recon.harness.slurm_queue import make_watcher

    watcher = make_watcher()
    watcher.from_queue = False
    watcher.register_job("7_0")
    assert watcher._make_command()[0] == "sacct"
    sacct = "JobID|State|NodeList\n7_0|RUNNING|node1\n7_0.0|RUNNING|node1\n"
    assert watcher.read_info(sacct)["7_0"]["State"] == "RUNNING"
