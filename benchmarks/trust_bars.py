"""Wall-clock bars of the run folders and the refusals, measured on this machine (not in the tests, which
never time anything).

- Two runs on one folder, ``--tries`` times: while the first (the loop, python mode) holds the folder, the
  second is started; its exit status and time to exit, then the first's status and whether its folder holds
  its own files alone.
- SIGINT ``--after`` seconds into a run of the loop: the exit status, whether stderr has a traceback, and the
  last logged time.
- Each bad input of the trust issue: the exit status, the time to exit and the message's first words.

Run from the repository root: ``python benchmarks/trust_bars.py [--tries 5] [--after 2]``.
"""

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LOOP = ROOT / "scenarios" / "loop.yaml"
FWEMU = [sys.executable, "-m", "fwemu_drake.cli"]


def two_runs(folder: Path) -> str:
    """One try of two runs on ``folder``: a table row."""
    first = subprocess.Popen([*FWEMU, "run", str(LOOP), "--out", str(folder), "--quiet", "--no-figures"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lock = folder / ".fwemu-lock"
    while not (lock.is_file() and f"pid {first.pid}" in lock.read_text()):
        time.sleep(0.01)
    start = time.perf_counter()
    second = subprocess.run([*FWEMU, "run", str(LOOP), "--out", str(folder), "--quiet"], capture_output=True,
                            text=True)
    refused_s = time.perf_counter() - start
    running = first.poll() is None
    first.communicate()
    marker = json.loads((folder / ".fwemu-run.json").read_text())
    files = sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))
    intact = (first.returncode == 0 and files == sorted(marker["files"])
              and json.loads((folder / "metrics.json").read_text())["status"] == "completed")
    named = f"pid {first.pid}" in second.stderr
    return (f"| {second.returncode} | {refused_s:.2f} | {'yes' if named else 'no'} | {'yes' if running else 'no'} | "
            f"{first.returncode} | {'yes' if intact else 'no'} |")


def interrupted(folder: Path, after_s: float) -> str:
    """SIGINT ``after_s`` into the loop: a table row."""
    run = subprocess.Popen([*FWEMU, "run", str(LOOP), "--out", str(folder), "--no-figures"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    time.sleep(after_s)
    run.send_signal(signal.SIGINT)
    _, stderr = run.communicate()
    rows = (folder / "trajectory.csv").read_text().splitlines()[1:] if (folder / "trajectory.csv").exists() else []
    last = float(rows[-1].split(",")[0]) if rows else float("nan")
    status = json.loads((folder / "metrics.json").read_text())["status"] if (folder / "metrics.json").exists() else "-"
    return (f"| {after_s:g} | {run.returncode} | {'yes' if 'Traceback' in stderr else 'no'} | {status} | {last:.2f} | "
            f"{stderr.strip().splitlines()[-1]} |")


BAD_INPUTS = [
    ("--out under /proc (run)", ["run", str(LOOP), "--out", "/proc/x"]),
    ("--out under /proc (diagrams)", ["diagrams", "--out", "/proc/x"]),
    ("duration_s 1e9 in fast mode", ["run", str(LOOP), "--out", "{tmp}/a", "--set",
                                     "{simulation_mode: fast, duration_s: 1.0e9}"]),
    ("a pilot thrust of 1e7 N", ["run", str(LOOP), "--out", "{tmp}/b", "--set", "pilot: [{time_s: 0, thrust_N: 1.0e7}]"]),
    ("a surface beyond its range", ["run", str(LOOP), "--out", "{tmp}/c", "--set",
                                    "pilot: [{time_s: 0, aileron_rad: 0.7}]"]),
    ("a YAML parse error", ["run", "{tmp}/bad.yaml"]),
    ("an empty scenario", ["run", "{tmp}/empty.yaml"]),
]


def bad_input(tmp: Path, name: str, args: list[str]) -> str:
    args = [a.replace("{tmp}", str(tmp)) for a in args]
    start = time.perf_counter()
    run = subprocess.run([*FWEMU, *args], capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    return f"| {name} | {run.returncode} | {elapsed:.2f} | {run.stderr.strip().splitlines()[-1][:110]} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tries", type=int, default=5)
    parser.add_argument("--after", type=float, default=2.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print("| second run's exit | its time to exit (s) | names the holder | first still running then | "
              "first run's exit | first's folder intact |\n|---|---|---|---|---|---|")
        for i in range(args.tries):
            print(two_runs(tmp / f"two_{i}"), flush=True)
        print("\n| SIGINT after (s) | exit | traceback | status | last logged t (s) | last line |\n|---|---|---|---|---|---|")
        print(interrupted(tmp / "interrupted", args.after), flush=True)
        (tmp / "bad.yaml").write_text("name: x\nduration_s: [1\n")
        (tmp / "empty.yaml").write_text("")
        print("\n| bad input | exit | time to exit (s) | message |\n|---|---|---|---|")
        for name, bad in BAD_INPUTS:
            print(bad_input(tmp, name, bad), flush=True)


if __name__ == "__main__":
    main()
