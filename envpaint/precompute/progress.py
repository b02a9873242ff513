"""The precompute's progress on the terminal: vertices per second while it works, "cached"
when the transfer came from the cache.

A ``Progress`` callback gets ``(done, total)``. ``precompute`` reports ``(0, total)`` before
its first ray and then after each chunk; a transfer loaded from the cache is reported as a
single ``(total, total)``. So the bar's clock starts with the work (its rate is the ray
casting's, not a cache read's), and a first report that is already complete is a cache hit.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

Progress = Callable[[int, int], None]


def progress_bar(label: str = "precompute", *, enabled: bool = True,
                 unit: str | None = "vertices") -> Progress | None:
    """A tqdm bar on stderr (None when not ``enabled``). ``unit=None``: the counts are not
    items (e.g. a fraction in thousandths), so the bar shows a percentage and no rate."""
    if not enabled:
        return None
    from tqdm import tqdm

    bar: list[tqdm] = []

    def update(done: int, total: int) -> None:
        if not bar:
            if done >= total:
                what = f" ({total:,} {unit})" if unit else ""
                sys.stderr.write(f"{label}: cached{what}\n")
                bar.append(tqdm(disable=True))
                return
            bar.append(_new_bar(tqdm, label, total, unit))
        if bar[0].disable:
            return
        bar[0].update(done - bar[0].n)
        if done >= total:
            bar[0].close()

    return update


def _new_bar(tqdm: type, label: str, total: int, unit: str | None):
    if unit is None:
        return tqdm(total=total, desc=label, file=sys.stderr, leave=False,
                    bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}")
    return tqdm(total=total, desc=label, unit=f" {unit}", file=sys.stderr, leave=False,
                unit_scale=True)
