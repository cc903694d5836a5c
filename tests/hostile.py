"""Running one command line as a hostile input: in a fork of a process that imported piprl once, in a sandbox folder
of its own, under a memory limit and an alarm. What came of it: exit code, stderr, and what it wrote where."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

MEMORY_BYTES = 3 * 1024 ** 3  # address space: piprl with PyTorch imported takes about 1 GiB of it
TIMEOUT_S = 30

# The server reads one JSON request per line, forks, and in the child runs ``piprl.cli.main`` with the limits set;
# it answers with the child's exit status. The heavy imports happen once, before any fork.
_SERVER = r"""
import json, os, resource, signal, sys, time
import torch
torch.set_num_threads(1)
import piprl.cli, piprl.experiments.evaluate, piprl.experiments.train, piprl.experiments.compare
import piprl.experiments.reproduce, piprl.navigation.envs, piprl.radio.cache, piprl.radio.classifier
from piprl.cli import main
print("ready", flush=True)
for line in sys.stdin:
    req = json.loads(line)
    pid = os.fork()
    if pid == 0:
        try:
            os.chdir(req["cwd"])
            os.environ.update(req["env"])
            out = os.open(req["stdout"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            err = os.open(req["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(out, 1)
            os.dup2(err, 2)
            sys.stdout = os.fdopen(1, "w", buffering=1)
            sys.stderr = os.fdopen(2, "w", buffering=1)
            resource.setrlimit(resource.RLIMIT_AS, (req["memory"], req["memory"]))
            signal.alarm(req["timeout"])
            try:
                code = main(req["argv"])
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else 1
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(locals().get("code", 99))
    t0 = time.perf_counter()
    _, status, usage = os.wait4(pid, 0)
    print(json.dumps({"code": os.waitstatus_to_exitcode(status), "peak_rss_kb": usage.ru_maxrss,
                      "seconds": time.perf_counter() - t0}), flush=True)
"""


@dataclass
class Outcome:
    """What one hostile command did."""

    argv: list[str]
    code: int  # exit code; negative: killed by that signal (SIGALRM: it hung)
    stderr: str
    stdout: str
    written_outside: list[str]  # files and folders it created or changed outside its output folder
    peak_rss_kb: int = 0  # the child's peak resident memory (it shares what the server had imported)
    seconds: float = 0.0

    @property
    def lines(self) -> list[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]


class Server:
    """One long-lived process that runs command lines in forks of itself."""

    def __init__(self):
        env = {**os.environ, "PYTHONWARNINGS": "ignore"}
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=env)
        assert self.proc.stdout.readline().strip() == "ready"

    def run(self, argv: list[str], sandbox: Path, out: Path | None = None, memory: int = MEMORY_BYTES,
            timeout: int = TIMEOUT_S) -> Outcome:
        """``piprl ARGV`` with ``sandbox`` as its working directory, home and cache; ``out`` (inside the sandbox)
        may be written, nothing else may change."""
        before = _snapshot(sandbox, out)
        streams = sandbox.parent / f".{sandbox.name}.streams"
        streams.mkdir(exist_ok=True)
        req = {"argv": argv, "cwd": str(sandbox), "memory": memory, "timeout": timeout,
               "stdout": str(streams / "out"), "stderr": str(streams / "err"),
               "env": {"HOME": str(sandbox), "PIPRL_CACHE_DIR": str(sandbox / ".cache"), "TMPDIR": str(sandbox),
                       "MPLCONFIGDIR": str(streams / "matplotlib")}}  # matplotlib's font cache is not piprl's
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        answer = json.loads(self.proc.stdout.readline())
        after = _snapshot(sandbox, out)
        changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
        return Outcome(argv, answer["code"], (streams / "err").read_text(errors="replace"),
                       (streams / "out").read_text(errors="replace"), changed, answer["peak_rss_kb"],
                       answer["seconds"])

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def _snapshot(root: Path, skip: Path | None) -> dict[str, tuple]:
    """Every path below ``root`` but those in ``skip``, with its type, size and modification time."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if skip is not None and (here == skip or skip in here.parents):
            dirnames[:] = []
            continue
        for name in dirnames + filenames:
            p = here / name
            if skip is not None and p == skip:
                continue
            st = p.lstat()
            out[str(p.relative_to(root))] = (st.st_mode, st.st_size if not p.is_dir() else 0, st.st_mtime_ns)
    return out
