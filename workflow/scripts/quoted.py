"""The per-seed numbers that learning.md's prose and hand tables quote, checked against the files they
come from. learning.md writes a setting's seeds as "a / b / c" (seeds 0 / 1 / 2, "0.917 / 0.900",
"57% / 67%"); every such group must be the per-seed values, at the precision quoted, of one number
that the study's records (results/benchmarks/learning/<setting>/seed<k>.json) or the peer check
(peer.json) hold or that follows from a record's curve: a summary field, where its curve first
reaches a success rate, the mean of its progress evaluations in a 40000-step window. A group that
no source gives is a problem, unless NOT_IN_A_RECORD names it with the reason.

    python workflow/scripts/quoted.py results/benchmarks/learning.md
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

# The groups learning.md quotes from what no kept file holds, each with where it comes from.
_STOPPED = "one seed's curve at 48000 and 80000 steps (blank_default's record and learning/stopped_probes.txt)"
_PINNED_200K = "the same seeds' 200000-step pinned runs (results/eval/ before the decisive run; git history keeps them)"
_NO_STAGES = ("fishbone_clars_400k, whose records were kept before a record held its stage changes: where it entered "
              "fishbone, and its curve counted from there")
NOT_IN_A_RECORD = {
    "48000 / 80000": _STOPPED, "0.56 / 0.97": _STOPPED, "0.71 / 0.99": _STOPPED, "0.31 / 0.85": _STOPPED,
    "0.840 / 0.860": _PINNED_200K, "0.923 / 0.970": _PINNED_200K, "0.357 / 0.380": _PINNED_200K,
    "134000 / 120000": _NO_STAGES, "0.11 / 0.14": _NO_STAGES, "0.32 / 0.39": _NO_STAGES, "0.51 / 0.52": _NO_STAGES,
    "0.73 / 0.69": _NO_STAGES, "0.85 / 0.86": _NO_STAGES, "158000 / 156000": _NO_STAGES,
}
THRESHOLDS = (0.5, 0.8, 0.9, 0.95)  # "first reached 0.9 at ..."
WINDOW = 40000  # the env-step windows learning.md averages progress evaluations over
GROUP = re.compile(r"(?<![\w.])\d[\d.,]*%?(?: / \d[\d.,]*%?)+")


def _leaves(value, path=""):
    """(path, number) for every number in a JSON value, and (path, list) for every list of numbers."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path, float(value)
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _leaves(item, f"{path}.{key}" if path else key)
    elif isinstance(value, list):
        if value and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            yield path, [float(v) for v in value]
        for i, item in enumerate(value):
            yield from _leaves(item, f"{path}[{i}]")


def record_numbers(record: dict) -> dict[str, float | list[float]]:
    """A study record's numbers by name: its fields (not the curve), and from its curve where it first
    reaches each of THRESHOLDS (also counted from entering the training map) and its window means."""
    numbers = dict(_leaves({k: v for k, v in record.items() if k != "curve"}))
    steps, rates = record["curve"]["env_steps"], record["curve"]["greedy_success_rate"]
    train_map = record["final_eval"]["map"]
    entered = [c["env_steps"] for c in record.get("stage_changes", []) if c["map"] == train_map]
    origins = {"": 0, **({"since entering ": entered[-1]} if entered else {})}
    for since, origin in origins.items():
        for threshold in THRESHOLDS:
            first = next((s for s, r in zip(steps, rates, strict=True) if r >= threshold), None)
            if first is not None:
                numbers[f"first {threshold} {since}"] = float(first - origin)
        for start in range(0, steps[-1], WINDOW):
            window = [r for s, r in zip(steps, rates, strict=True) if start < s - origin <= start + WINDOW]
            if window:
                numbers[f"mean {since}({start}, {start + WINDOW}]"] = sum(window) / len(window)
    return numbers


def sources(benchmarks: Path) -> list[list[float]]:
    """Every sequence a group may quote: each number's values over a setting's seeds (in seed
    order), and each list of numbers in one record (per action, say)."""
    found = []
    for setting in sorted(p for p in (benchmarks / "learning").iterdir() if p.is_dir()):
        files = sorted(setting.glob("seed*.json"), key=lambda p: int(p.stem.removeprefix("seed")))
        if not files:
            continue
        numbers = [record_numbers(json.loads(p.read_text(encoding="utf-8"))) for p in files]
        found += [v for seed in numbers for v in seed.values() if isinstance(v, list)]
        found += _across_seeds(numbers)
    peer = json.loads((benchmarks / "peer.json").read_text(encoding="utf-8"))
    for side in ("ours", "sb3"):
        found += _across_seeds([dict(_leaves(run)) for run in sorted(peer[side]["runs"], key=lambda r: r["seed"])])
    return found


def _across_seeds(per_seed: list[dict]) -> list[list[float]]:
    """Each number that every seed's dict holds, as its values in seed order."""
    names = set.intersection(*(set(numbers) for numbers in per_seed))
    return [[numbers[name] for numbers in per_seed] for name in names
            if all(isinstance(numbers[name], float) for numbers in per_seed)]


def _agrees(quoted: str, value: float) -> bool:
    """``quoted`` ("0.917", "57%", "80,016") is ``value`` rounded to the digits it shows."""
    digits = quoted.rstrip("%").replace(",", "")
    places = len(digits.partition(".")[2])
    shown = value * 100 if quoted.endswith("%") else value
    return abs(shown - float(digits)) <= 0.5 * 10 ** -places + 1e-9


def quotes(quoted: list[str], values: list[float]) -> bool:
    """The group is these values, or a run of consecutive ones (the first two seeds of three, say)."""
    return any(all(_agrees(q, v) for q, v in zip(quoted, values[start:], strict=False))
               for start in range(len(values) - len(quoted) + 1))


def learning_problems(learning_md: Path) -> list[str]:
    """One line per group of learning.md's prose (above the generated table) that no source gives."""
    text = learning_md.read_text(encoding="utf-8").split("<!-- runs:begin", 1)[0]
    known = sources(learning_md.parent)
    problems = []
    for match in GROUP.finditer(text):
        group = match.group(0).rstrip(".,")
        if group in NOT_IN_A_RECORD or any(quotes(group.split(" / "), values) for values in known):
            continue
        line = text.count("\n", 0, match.start()) + 1
        problems.append(f"{learning_md}:{line}: '{group}' is no study record's or peer.json's per-seed values")
    return problems


if __name__ == "__main__":
    found = learning_problems(Path(sys.argv[1]))
    print("\n".join(found) or f"{sys.argv[1]}: every per-seed group is its records' values")
    sys.exit(1 if found else 0)
