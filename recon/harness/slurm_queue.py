"""Slurm job states for the submitit launcher on a cluster that keeps no accounting.

submitit learns how a job ended from ``sacct``. Without accounting storage every poll fails
(a "Bypassing sacct error" warning each time), and a job that ends without a result (cancelled,
killed, out of time) is never seen to end, so the sweep would wait for it forever.
``QueueWatcher`` asks the controller once (``scontrol show config``): with accounting it is
submitit's own watcher; without, it reads the states from ``squeue --states=all`` (the
controller remembers ended jobs for ``MinJobAge`` seconds) and counts a job the controller no
longer lists as ended. ``SlurmQueueStatus`` is the Hydra callback that puts it in place before
the launcher submits anything (``conf/hydra/launcher/slurm.yaml``).
"""

from __future__ import annotations

import logging
import subprocess
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger("recon.run")

HEADER = "JobID|State|NodeList"  # the columns submitit's parser reads, as sacct names them
ENDED = "ENDED"  # a job the controller no longer lists: done, and how is no longer known


def accounting_type() -> str | None:
    """The cluster's ``AccountingStorageType`` (e.g. ``accounting_storage/none``), or None
    when ``scontrol`` cannot say."""
    try:
        done = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True,
                              timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    for line in done.stdout.splitlines():
        key, _, value = line.partition("=")
        if key.strip() == "AccountingStorageType":
            return value.strip()
    return None


def make_watcher(delay_s: int = 600) -> Any:
    """A submitit ``SlurmInfoWatcher`` that falls back to ``squeue`` without accounting."""
    from submitit.slurm.slurm import SlurmInfoWatcher

    class QueueWatcher(SlurmInfoWatcher):
        def __init__(self, delay_s: int) -> None:
            super().__init__(delay_s=delay_s)
            self.from_queue: bool | None = None  # decided on the first poll

        def _decide(self) -> bool:
            if self.from_queue is None:
                kind = accounting_type()
                self.from_queue = kind == "accounting_storage/none"
                if self.from_queue:
                    log.info("Slurm keeps no accounting (AccountingStorageType=%s): job states "
                             "come from squeue instead of sacct", kind)
            return self.from_queue

        def _make_command(self) -> list[str] | None:
            command = super()._make_command()
            if command is None or not self._decide():
                return command
            return ["squeue", "--me", "--noheader", "--states=all", "--array",
                    "--format=%i|%T|%N"]  # the HEADER columns

        def read_info(self, string: bytes | str) -> dict[str, dict[str, str]]:
            if not self.from_queue:
                return super().read_info(string)
            text = string.decode() if isinstance(string, bytes) else string
            info = super().read_info(f"{HEADER}\n{text}")
            listed = {job_id.split("_")[0] for job_id in info}
            for job_id in self._registered - self._finished:
                if job_id.split("_")[0] not in listed:
                    info[job_id] = {"JobID": job_id, "State": ENDED, "NodeList": ""}
            return info

    return QueueWatcher(delay_s)


def use_queue_watcher() -> None:
    """Make submitit's Slurm jobs use ``QueueWatcher`` (a no-op when it already does)."""
    from submitit.slurm.slurm import SlurmJob

    if not hasattr(SlurmJob.watcher, "from_queue"):
        SlurmJob.watcher = make_watcher()


class SlurmQueueStatus(Callback):
    """Hydra callback: job states from squeue when the cluster has no accounting."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        use_queue_watcher()
