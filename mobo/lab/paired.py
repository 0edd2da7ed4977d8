"""Paired comparison of methods on the same episodes: Wilson intervals and McNemar's test.

Every method of a split runs on the same worlds with the same seeds
(:func:`mobo.lab.splits.split_jobs`), so outcomes pair up by episode key (scenario, world
seed, seed, plant, preset-free). :func:`paired_table` compares each method's success with a
reference method's on the episodes both ran: the success rate with its Wilson 95 % interval
(:func:`mobo.lab.intervals.wilson`), the discordant pairs (b: the method succeeded where the
reference failed; c: the reverse) and the exact two-sided McNemar p-value (the binomial test
of b against b + c at 1/2; :func:`mcnemar_exact`). Contact-free rates get the same
treatment (``field="contact_free"``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from mobo.exceptions import ConfigError
from mobo.lab.intervals import wilson

__all__ = ["episode_key", "mcnemar_exact", "paired_markdown", "paired_table", "row_label"]


def episode_key(record: Mapping[str, Any]) -> tuple[Any, ...]:
    """The key that pairs one method's episode with another's: scenario, world, seed, plant."""
    return (record.get("scenario"), record.get("world_seed"), record.get("seed"),
            record.get("plant"))


def mcnemar_exact(b: int, c: int) -> float:
    """Exact two-sided McNemar p-value of ``b`` and ``c`` discordant pairs (1.0 when none).

    ``p = min(1, 2 P(X <= min(b, c)))`` with X ~ Binomial(b + c, 1/2).
    """
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def row_label(record: Mapping[str, Any], by_preset: bool = False) -> str:
    """A record's row: its method, or ``method [preset]`` with ``by_preset``."""
    method = str(record["method"])
    preset = record.get("preset")
    return f"{method} [{preset}]" if by_preset and preset else method


def _outcomes(records: Sequence[Mapping[str, Any]], field: str,
              by_preset: bool) -> dict[str, dict[Any, bool]]:
    """Row label -> episode key -> the boolean ``field`` (one record per label and key)."""
    out: dict[str, dict[Any, bool]] = {}
    for r in records:
        if field not in r:
            raise ConfigError(field, f"a record of {r.get('method')!r} has no {field!r}")
        out.setdefault(row_label(r, by_preset), {})[episode_key(r)] = bool(r[field])
    return out


def paired_table(records: Sequence[Mapping[str, Any]], reference: str,
                 field: str = "success", by_preset: bool = False) -> list[dict[str, Any]]:
    """One row per method: its rate, Wilson interval and McNemar test against ``reference``.

    Args:
        records: episode records (``mobo compare --json``).
        reference: the method every other is paired with.
        field: the boolean outcome compared (``success`` or ``contact_free``).
        by_preset: a row per method and preset (:func:`row_label`; ``reference`` is then a
            label such as ``"iwgp [tuned-cylinder-iwgp]"``).

    Returns:
        Rows with ``method``, ``n`` (episodes), ``rate``, ``lo``, ``hi`` (Wilson 95 %),
        ``paired`` (episodes shared with the reference), ``b``, ``c`` and ``p`` (``None``
        for the reference itself).

    Raises:
        ConfigError: ``reference`` has no records, or a record lacks ``field``.

    """
    by_method = _outcomes(records, field, by_preset)
    if reference not in by_method:
        raise ConfigError("versus", f"no records of the reference method {reference!r} "
                                    f"(methods: {', '.join(sorted(by_method))})")
    ref = by_method[reference]
    rows = []
    for method, outcomes in by_method.items():
        k, n = sum(outcomes.values()), len(outcomes)
        lo, hi = wilson(k, n)
        row: dict[str, Any] = {"method": method, "n": n, "rate": k / n, "lo": lo, "hi": hi,
                               "paired": None, "b": None, "c": None, "p": None}
        if method != reference:
            shared = sorted(set(outcomes) & set(ref), key=repr)
            b = sum(outcomes[e] and not ref[e] for e in shared)
            c = sum(ref[e] and not outcomes[e] for e in shared)
            row.update(paired=len(shared), b=b, c=c, p=mcnemar_exact(b, c))
        rows.append(row)
    return rows


def paired_markdown(rows: Sequence[Mapping[str, Any]], reference: str,
                    field: str = "success") -> str:
    """:func:`paired_table` rows as a markdown table."""
    head = (f"| method | n | {field} | Wilson 95 % | paired with {reference} | "
            f"b (only this) | c (only {reference}) | McNemar p |")
    lines = [head, "|---|---:|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        tail = ("(reference) | | | |" if r["p"] is None else
                f"{r['paired']} | {r['b']} | {r['c']} | {r['p']:.3g} |")
        lines.append(f"| {r['method']} | {r['n']} | {100 * r['rate']:.1f} % | "
                     f"[{100 * r['lo']:.1f}, {100 * r['hi']:.1f}] | {tail}")
    return "\n".join(lines)
