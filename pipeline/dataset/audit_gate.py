"""Stop a dataset job as soon as its labels can no longer pass the audit.

The audit gate (``audit.min_agreement``) used to be read once, when the last shard was
made: a dataset whose labels agree with the exact audit on 97 % of the edges cost its full
CPU bill (PCTSPTW-50: some 40 CPU-hours) before the job failed. :class:`AuditGate` adds up
the audit of every shard as it is saved, and once enough edges are audited and even an
optimistic bound on the agreement lies below the threshold, the job stops with
:class:`AuditHopeless`, naming the figures. The shards made so far are kept, and a rerun
stops again at once (the gate starts from the shards on disk) unless the labels changed
(another config) or the threshold did.

The bound is Wilson's upper bound at ``Z`` standard deviations. It is checked after every
shard, and an audited route's edges are not independent draws, so ``Z`` is set well above
a single test's 99.9 % (3.1): a dataset whose true agreement meets the threshold is not
stopped by bad luck in its first shards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rex.errors import RexError

#: audited edges before the gate may stop a job (about 80 PCTSPTW-50 routes)
MIN_EDGES = 2000
#: standard deviations of the optimistic bound (see the module docstring)
Z = 4.0


class AuditHopeless(RexError):
    """The labels audited so far cannot reach ``audit.min_agreement``; names the figures."""


def agreement_upper_bound(same: int, edges: int, z: float = Z) -> float:
    """Wilson's upper bound on the agreement share after ``same`` of ``edges`` agreed."""
    if edges <= 0:
        return 1.0
    p = same / edges
    centre = p + z * z / (2 * edges)
    spread = z * math.sqrt(p * (1 - p) / edges + z * z / (4 * edges * edges))
    return min(1.0, (centre + spread) / (1 + z * z / edges))


@dataclass
class AuditGate:
    """The running audit of a dataset job: agreeing and audited edges so far.

    Parameters
    ----------
    min_agreement : float
        The config's ``audit.min_agreement``.
    same, edges : int
        Agreeing and audited edges counted so far (the shards already on disk).
    """

    min_agreement: float
    same: int = 0
    edges: int = 0

    @classmethod
    def for_config(cls, config) -> AuditGate:
        """The gate of ``config``'s dataset, started from the audits of its saved shards."""
        from pipeline.dataset.card import audit_summary

        gate = cls(config.audit.min_agreement)
        summary = audit_summary(config)
        if summary is not None:
            gate.same, gate.edges = int(np.trace(summary.confusion)), int(summary.edges)
        return gate

    def add(self, audit: dict | None) -> None:
        """Count one saved shard's audit (its ``confusion`` counts; None: not audited)."""
        if not audit:
            return
        confusion = np.asarray(audit["confusion"], dtype=np.int64)
        self.same += int(np.trace(confusion))
        self.edges += int(confusion.sum())

    def verdict(self) -> str | None:
        """Why the job should stop now, or None while the threshold is still within reach."""
        if self.edges < MIN_EDGES:
            return None
        upper = agreement_upper_bound(self.same, self.edges)
        if upper >= self.min_agreement:
            return None
        return (
            f"labels agree with the audit on {100 * self.same / self.edges:.2f} % of the "
            f"{self.edges} edges audited so far (at most {100 * upper:.2f} % at {Z:g} standard "
            f"deviations), below audit.min_agreement={100 * self.min_agreement:.2f} %: the "
            "dataset would fail its audit, so the job stops here (the shards made are kept)"
        )
