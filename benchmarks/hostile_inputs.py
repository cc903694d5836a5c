"""Every case of the hostile-input suite, as a user would see it: exit code, the line printed, time and peak memory.

Runs the cases of ``tests/test_hostile_cli.py`` through the same forking server (each in its own sandbox, under
3 GiB of address space and a 30 s alarm) and prints one row per case, then the slowest and the most memory-hungry.
The last line is JSON.

    python benchmarks/hostile_inputs.py
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    from tests.hostile import Server
    from tests.test_hostile_cli import CASES

    server = Server()
    rows = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for i, (case, make, argv, _, out) in enumerate(CASES):
                sandbox = Path(tmp) / f"case{i}"
                sandbox.mkdir()
                if make is not None:
                    make(sandbox)
                got = server.run(argv, sandbox, sandbox / out if out else None)
                line = next((x for x in got.lines if "%|" not in x), "")
                rows.append({"case": case, "code": got.code, "line": line, "seconds": round(got.seconds, 2),
                             "peak_rss_mb": round(got.peak_rss_kb / 1024), "written_outside": got.written_outside})
                print(f"{got.code:>3}  {got.seconds:5.2f} s {got.peak_rss_kb / 1024:6.0f} MB  {case:<40} {line[:150]}")
    finally:
        server.close()
    slowest = max(rows, key=lambda r: r["seconds"])
    hungriest = max(rows, key=lambda r: r["peak_rss_mb"])
    print(f"{len(rows)} cases; slowest {slowest['case']!r} {slowest['seconds']} s; most memory "
          f"{hungriest['case']!r} {hungriest['peak_rss_mb']} MB (peak resident, the imported piprl included)")
    print(json.dumps({"cases": len(rows), "slowest": slowest, "most_memory": hungriest,
                      "exit_codes": sorted({r["code"] for r in rows})}))


if __name__ == "__main__":
    main()
