"""How often each property test reached the branch it checks.

A property test counts its cases and the cases that reached each checked
branch in ``counter(name)``, and ends with ``require(...)``: at least a quarter
of its cases must reach the branch (else it checks too little). The counts are
printed at the end of the pytest run ("branch reach").
"""

from __future__ import annotations

from collections import Counter

COUNTS: dict[str, Counter[str]] = {}


def counter(name: str) -> Counter[str]:
    """A fresh counter for the property test ``name`` (kept for the summary)."""
    COUNTS[name] = Counter()
    return COUNTS[name]


def require(counts: Counter[str], *branches: str, of: str = "cases", share: float = 0.25
            ) -> None:
    """Each branch was reached by at least ``share`` of the ``of`` cases."""
    for branch in branches:
        assert counts[branch] >= share * counts[of] > 0, (branch, dict(counts))
