"""How much memory a run needs, checked before anything is allocated.

A mistyped step (``--dt 1e-9``), horizon or population asks for arrays larger than the
machine: refusing it up front with the estimate is better than a ``MemoryError`` after the
model is built, or a machine that swaps.
"""

from __future__ import annotations

from pidga.exceptions import ConfigError

#: Share of the available memory a single run may plan to use.
MEMORY_SHARE = 0.8
#: Plans below this many bytes are never refused, and cost no look at the system.
MEMORY_CHECK_FROM = 256 * 2**20


def available_memory() -> int:
    """Bytes of memory available to new allocations (Linux ``MemAvailable``; else 8 GiB)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 8 * 2**30


def check_memory(needed: float, what: str, field: str) -> None:
    """Refuse with :class:`ConfigError` on ``field`` when ``needed`` bytes exceed the budget."""
    if needed < MEMORY_CHECK_FROM:
        return
    budget = MEMORY_SHARE * available_memory()
    if needed > budget:
        raise ConfigError(
            field,
            f"{what} needs about {_size(needed)} of memory, {_size(budget)} is available "
            f"({MEMORY_SHARE:.0%} of what is free)",
        )


def _size(n: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 1024:.3g} KiB"
