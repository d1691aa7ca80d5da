"""One job pool for every protocol that runs ``lovmm`` commands: local processes or Ray.

A :class:`Job` is a ``lovmm`` command line with its log file and its done marker. The marker holds
the job's content key (the command and the bytes of every config file it names), so a finished
job is never run again, and a job whose command or configs changed is a new job. The same jobs run
on two backends:

- ``local`` (the default): ``parallel`` subprocesses at a time, each with ``threads`` torch threads;
- ``ray``: one Ray task per job on a Ray cluster (``ray.init(address=...)``, or a local instance
  with ``parallel`` CPUs), each running the same subprocess (``pip install lovmm[ray]``).

Training inside a job keeps Lightning's own strategies (``--trainer.strategy=ddp``); the pool only
schedules whole commands.
"""

from __future__ import annotations

import hashlib
import json
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lovmm.errors import LovmmError

BACKENDS = ("local", "ray")


class JobError(LovmmError, RuntimeError):
    """A job of a phase failed (the message names it and its log); rerunning resumes."""


def lovmm_argv(*args: str) -> list[str]:
    """``lovmm ARGS`` as this interpreter runs it."""
    return [sys.executable, "-m", "lovmm.cli", *args]


def shown(argv: list[str]) -> str:
    """A command as a user types it (``lovmm ...``)."""
    head = [sys.executable, "-m", "lovmm.cli"]
    return shlex.join(["lovmm", *argv[3:]] if argv[:3] == head else argv)


def _config_files(args: list[str]) -> list[Path]:
    """The config files a ``lovmm`` command names (``--config C``, ``untrained:C+D``)."""
    out: list[Path] = []
    for prev, a in zip(["", *args], args):
        if prev == "--config":
            out.append(Path(a))
        elif a.startswith("untrained:"):
            out += [Path(c) for c in a[len("untrained:"):].split("+") if c]
    return out


def content_key(args: list[str], ignore_prefixes: tuple[str, ...] = ("--ckpt_path=",), root: Path | None = None) -> str:
    """A short hash of a command and of the bytes of the config files it names (resume by content).

    ``root``: where the command's relative config paths are read from (the checkout the jobs run in;
    default the working directory). The paths are hashed as written, so the same command and configs
    give the same key in any clone or worktree of the repository, wherever it lies."""
    h = hashlib.sha256()
    for a in args:
        if not a.startswith(ignore_prefixes):
            h.update(a.encode() + b"\0")
    for path in _config_files(list(args)):
        full = path if root is None or path.is_absolute() else root / path
        h.update(full.read_bytes() if full.is_file() else f"<missing {path}>".encode())
    return h.hexdigest()[:16]


@dataclass
class Job:
    """One ``lovmm`` command: ``args`` (without ``lovmm``), its log and its done marker."""

    name: str
    args: list[str]
    log: Path
    done: Path
    key: str = ""
    resume_args: list[str] = field(default_factory=list)  # added to the command, not to the key (--ckpt_path)

    def __post_init__(self) -> None:
        if not self.key:
            self.key = content_key(self.args)

    @property
    def argv(self) -> list[str]:
        return lovmm_argv(*self.args, *self.resume_args)

    def finished(self) -> bool:
        """Whether this job (this content key) ran to success before."""
        if not self.done.is_file():
            return False
        try:
            return json.loads(self.done.read_text()).get("key") == self.key
        except (OSError, ValueError):
            return False


def done_times(jobs: list[Job]) -> list[tuple[float, float]]:
    """(start, end) in epoch seconds of each finished job's successful run, from its done marker
    (``finished`` less ``seconds``); jobs without both fields are left out."""
    import calendar

    spans = []
    for job in jobs:
        if not job.finished():
            continue
        try:
            done = json.loads(job.done.read_text())
            end = calendar.timegm(time.strptime(done["finished"], "%Y-%m-%dT%H:%M:%SZ"))
            spans.append((end - float(done["seconds"]), float(end)))
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return spans


def wall_seconds(spans: list[tuple[float, float]]) -> float:
    """The length of the union of (start, end) spans: the wall time during which at least one of a
    phase's jobs ran (parallel jobs counted once, the gaps between sessions not at all)."""
    total, end = 0.0, float("-inf")
    for a, b in sorted(spans):
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


def _run_subprocess(argv: list[str], log: str, env: dict[str, str] | None, cwd: str) -> tuple[int, str]:
    """Run one command with its output appended to ``log``: its exit status and the CPU it ran on (a
    Ray task runs this, on whichever node Ray chose)."""
    from lovmm.models.precision import cpu_label

    Path(log).parent.mkdir(parents=True, exist_ok=True)
    with open(log, "a") as f:
        f.write(f"$ {shown(argv)}\n")
        f.flush()
        rc = subprocess.run(argv, stdout=f, stderr=subprocess.STDOUT, cwd=cwd, env=env, check=False).returncode
    return rc, cpu_label()


def _tail(log: Path) -> str:
    lines = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()] if log.is_file() else []
    return lines[-1][:300] if lines else ""


class Pool:
    """Runs a phase's jobs on one backend; skips finished ones; raises :class:`JobError` on a failure."""

    def __init__(self, backend: str = "local", parallel: int = 1, threads: int = 1, cwd: str | Path = ".",
                 dry: bool = False, ray_address: str | None = None, quiet: bool = False) -> None:
        if backend not in BACKENDS:
            raise JobError(f"unknown job backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        from lovmm.threads import thread_env

        self.backend, self.parallel, self.threads = backend, max(1, int(parallel)), max(1, int(threads))
        self.cwd, self.dry, self.ray_address, self.quiet = str(cwd), dry, ray_address, quiet
        self.env = thread_env(self.threads)
        self.seconds: dict[str, float] = {}
        self.ran: list[str] = []

    def say(self, msg: str) -> None:
        if not self.quiet:
            print(msg, flush=True)

    def run(self, phase: str, jobs: list[Job]) -> list[Job]:
        """Run the jobs of ``phase`` not finished yet; the ones that ran."""
        todo = [j for j in jobs if not j.finished()]
        self.say(f"## {phase}: {len(jobs)} job(s), {len(jobs) - len(todo)} finished before")
        for j in todo:
            self.say(f"$ {shown(j.argv)}")
        if self.dry or not todo:
            return []
        failed: list[str] = []
        if self.backend == "ray":
            self._ray(phase, todo, failed)
        else:
            self._local(phase, todo, failed)
        if failed:
            raise JobError(f"{phase} failed: {failed[0]}"
                           + (f" (and {len(failed) - 1} more)" if len(failed) > 1 else "")
                           + "; rerun the same command to resume")
        return todo

    def _finish(self, phase: str, job: Job, rc: int, seconds: float, failed: list[str], cpu: str | None = None) -> None:
        """Record a job's end; ``cpu``: the machine it ran on (default: this one, the local backend's)."""
        from lovmm.core.atomic import atomic_write_json
        from lovmm.models.precision import cpu_label

        self.seconds[f"{phase} {job.name}"] = round(self.seconds.get(f"{phase} {job.name}", 0.0) + seconds, 1)
        self.ran.append(shown(job.argv))
        if rc != 0:
            failed.append(f"{job.name} (exit {rc}; {job.log}: {_tail(job.log)})")
            return
        atomic_write_json(job.done, {"key": job.key, "command": shown(job.argv), "seconds": round(seconds, 1),
                                     "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                                     "cpu": cpu or cpu_label()})  # the machine it ran on (a grid spans sessions)

    def _local(self, phase: str, todo: list[Job], failed: list[str]) -> None:
        pending, running = list(todo), []
        while pending or running:
            while pending and len(running) < self.parallel:
                job = pending.pop(0)
                job.log.parent.mkdir(parents=True, exist_ok=True)
                f = open(job.log, "a")  # noqa: SIM115 - closed when the process ends
                f.write(f"$ {shown(job.argv)}\n")
                f.flush()
                proc = subprocess.Popen(job.argv, stdout=f, stderr=subprocess.STDOUT, cwd=self.cwd, env=self.env)
                running.append((job, proc, f, time.time()))
            time.sleep(0.2)
            for item in list(running):
                job, proc, f, t0 = item
                if proc.poll() is None:
                    continue
                running.remove(item)
                f.close()
                self._finish(phase, job, proc.returncode, time.time() - t0, failed)

    def _ray(self, phase: str, todo: list[Job], failed: list[str]) -> None:
        try:
            import ray
        except ImportError:
            raise JobError("the ray backend needs Ray: pip install 'lovmm[ray]' (or choose --backend local)") from None
        if not ray.is_initialized():
            if self.ray_address:
                ray.init(address=self.ray_address, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(num_cpus=self.parallel, include_dashboard=False, log_to_driver=False)
        task = ray.remote(num_cpus=1)(_run_subprocess)
        started = {task.remote(j.argv, str(j.log), self.env, self.cwd): (j, time.time()) for j in todo}
        waiting = list(started)
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            job, t0 = started[ready[0]]
            rc, cpu = ray.get(ready[0])
            self._finish(phase, job, int(rc), time.time() - t0, failed, cpu=cpu)


def shard_of(jobs: list[Any], shard: str | None) -> list[Any]:
    """The jobs of shard ``K/N`` (the i-th job with i % N == K - 1), all of them without one."""
    if not shard:
        return jobs
    k, sep, n = str(shard).partition("/")
    if not sep or not k.isdigit() or not n.isdigit() or not 1 <= int(k) <= int(n):
        raise JobError(f"--shard takes K/N with 1 <= K <= N (e.g. 2/4 for a SLURM array), got {shard!r}")
    return [j for i, j in enumerate(jobs) if i % int(n) == int(k) - 1]
