"""Sizes checked before they are allocated: what a count or a width would take in memory,
estimated and refused above what this machine has, in one line naming the option."""

from __future__ import annotations

import os

GIB = 2**30


def physical_memory() -> int | None:
    """This machine's memory [bytes], or None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_fits(what: str, need: float, *, have: int | None = None) -> None:
    """A ValueError saying ``what`` needs ``need`` bytes where it exceeds this machine's memory
    (``have``: the memory to compare with, default the machine's)."""
    have = physical_memory() if have is None else have
    if have is not None and need > have:
        raise ValueError(f"{what} needs about {need / GIB:,.1f} GiB; this machine has {have / GIB:.1f} GiB")
