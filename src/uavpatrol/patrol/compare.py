"""``uavpatrol patrol compare``: two ``patrol bench`` runs of one set of routes, patrol by patrol.

Why: a change to the controller or the network rarely moves a route-completion rate by
more than chance does; it completes some patrols the other misses and misses some the
other completes (docs/history.md, 2026-12-14: 7 either way out of 240 for
variants whose totals differ by one). Comparing totals hides that; pairing the patrols
(same world, same GPS-noise draw) shows which ones changed, and the exact McNemar test
says how likely so lopsided a split of the changed ones is if the two were equally good.

Pure pairing and statistics here (:func:`pair_outcomes`, :func:`mcnemar_exact_p`,
:func:`comparison_text`); :func:`read_bench` is the one function that reads files.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.patrol.bench import completed_every_instruction, run_file_name

Key = tuple[str, int]
"""(world name, GPS-noise draw) of one patrol."""


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: the chance, if either run were as likely to be the
    one completing a patrol the other misses, of a split of the ``only_a + only_b``
    discordant patrols at least as lopsided as this one (binomial, p = 1/2). 1 for none."""
    if only_a < 0 or only_b < 0:
        raise ValueError(f"counts must be >= 0, got {only_a} and {only_b}")
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


@dataclass(frozen=True)
class PairedOutcomes:
    """Patrols flown in both runs, by outcome; each list sorted by (world, draw)."""

    only_a: list[Key]
    only_b: list[Key]
    both_failed: list[Key]
    both_completed: int

    @property
    def pairs(self) -> int:
        return len(self.only_a) + len(self.only_b) + len(self.both_failed) + self.both_completed

    @property
    def p_value(self) -> float:
        return mcnemar_exact_p(len(self.only_a), len(self.only_b))


def pair_outcomes(a: dict[Key, bool], b: dict[Key, bool]) -> PairedOutcomes:
    """Pair the patrols the two runs share; ValueError when they share none."""
    shared = sorted(set(a) & set(b))
    if not shared:
        raise ValueError("the two runs share no patrol (world and GPS-noise draw)")
    return PairedOutcomes(only_a=[k for k in shared if a[k] and not b[k]],
                          only_b=[k for k in shared if b[k] and not a[k]],
                          both_failed=[k for k in shared if not a[k] and not b[k]],
                          both_completed=sum(1 for k in shared if a[k] and b[k]))


def _where(report: dict) -> str:
    if "error" in report:
        return report["error"]
    return f"{report.get('end_reason', '?')} at {report.get('route_progress_m', float('nan')):.0f} m"


def comparison_text(name_a: str, name_b: str, reports_a: dict[Key, dict], reports_b: dict[Key, dict]) -> str:
    """The comparison as printed: totals over the shared patrols, the paired split and its
    p-value, then every patrol whose outcome differs and every one both runs miss."""
    paired = pair_outcomes({k: completed_every_instruction(r) for k, r in reports_a.items()},
                           {k: completed_every_instruction(r) for k, r in reports_b.items()})
    done_a = len(paired.only_a) + paired.both_completed
    done_b = len(paired.only_b) + paired.both_completed
    lines = [f"{paired.pairs} patrols flown in both runs (same world, same GPS-noise draw)",
             f"A {name_a}: {done_a} completed with every instruction followed",
             f"B {name_b}: {done_b} completed with every instruction followed",
             f"completed by A only: {len(paired.only_a)}, by B only: {len(paired.only_b)}, by neither: "
             f"{len(paired.both_failed)} (exact McNemar p = {paired.p_value:.3g}; "
             "below 0.05: unlikely to be chance)"]
    for title, keys, reports in (("A only (B's failure)", paired.only_a, reports_b),
                                 ("B only (A's failure)", paired.only_b, reports_a),
                                 ("neither (A's failure)", paired.both_failed, reports_a)):
        if keys:
            lines.append(f"{title}:")
            lines += [f"  {world} draw {draw}: {_where(reports[(world, draw)])}" for world, draw in keys]
    return "\n".join(lines)


def read_bench(folder: Path, policy: str | None) -> tuple[str, dict[Key, dict]]:
    """(policy row name, {(world, draw): report}) of a ``patrol bench`` output folder;
    ``policy`` None takes its first row that is not the oracle. UserError for a folder
    that is not a bench output or a row it does not have."""
    folder = Path(folder)
    try:
        table = json.loads((folder / "table.json").read_text())
        rows, draws = list(table["summary"]), list(table.get("noise_draws", range(table["noise_seeds"])))
    except FileNotFoundError:
        raise UserError(f"{folder} has no table.json; give a folder written by uavpatrol patrol bench") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise UserError(f"{folder}/table.json is not a `patrol bench` table ({exc}); fly the bench again") from exc
    if policy is None:
        others = [r for r in rows if r != "oracle"]
        policy = (others or rows)[0]
    if policy not in rows:
        raise UserError(f"{folder} has no policy row {policy!r}; its rows: {', '.join(rows)}")
    reports: dict[Key, dict] = {}
    for world in sorted(p for p in (folder / "runs").glob("*") if p.is_dir()):
        for draw in draws:
            file = world / run_file_name(policy, draw)
            if file.exists():
                try:
                    reports[(world.name, draw)] = json.loads(file.read_text())
                except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                    raise UserError(f"{file} is not readable JSON ({exc}); fly the bench again") from exc
    if not reports:
        raise UserError(f"{folder}/runs holds no patrol of {policy!r}; fly the bench again")
    return policy, reports
