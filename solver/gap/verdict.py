"""The verdicts of a model-gap run (docs/model-gap.md, "Verdicts").

A :class:`Verdict` is a ``str``: it is written to ``report.json`` and compared with the
verdicts of stored reports as its plain value.
"""

from __future__ import annotations

from enum import StrEnum


class Verdict(StrEnum):
    """What the data say about the model's gap."""

    NONE = "none"  # the model agrees within the noise
    EFFECT = "effect"  # a library effect (or more) explains the gap
    PARTIAL = "partial"  # the first effect explains most of the gap, not all
    WEAK = "weak"  # a gap too small to single out a library effect; the likeliest is given
    AMBIGUOUS = "ambiguous"  # library effects the data cannot tell apart
    UNEXPLAINED = "unexplained"  # no library effect explains the gap


#: The verdicts that name effects (a scorer counts a library truth named right only under these).
NAMING_VERDICTS = frozenset({Verdict.EFFECT, Verdict.PARTIAL, Verdict.WEAK})
