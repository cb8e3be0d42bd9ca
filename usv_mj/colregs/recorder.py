"""Batched recording of encounter tracks and their compliance, for the episode runner.

Call :meth:`ComplianceRecorder.record` once per control step with the tracker's encounter codes; the step
data are stored as whole ``(B, ...)`` arrays (no per-vessel work on the hot path). When a pair's code returns
to ``none`` (past and clear) or changes, or when :meth:`ComplianceRecorder.finish` closes an episode, that
encounter's track is judged by :func:`~usv_mj.colregs.compliance.evaluate_compliance`, batched over every
encounter that ended on that step. History older than the oldest open encounter is dropped.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.colregs.compliance import (
    RULES_BY_ENCOUNTER,
    ComplianceResult,
    Verdict,
    colregs_compliance_rate,
    evaluate_compliance,
    verdict_reason,
)
from usv_mj.colregs.config import ColregsConfig
from usv_mj.colregs.encounter import Encounter, encounter_name

_NONE = int(Encounter.NONE)  # a plain int: numpy compares arrays with IntEnum members through a slow path


@dataclasses.dataclass(frozen=True)
class EncounterRecord:
    """One judged encounter: where, when (s) and with what result."""

    env: int
    target: int
    start_time: float
    end_time: float
    result: ComplianceResult


class ComplianceRecorder:
    """Collects own/target tracks per ``(env, target)`` encounter and judges each when it ends.

    Attributes:
        records: Every judged encounter so far, in the order they ended.
    """

    _OWN_FIELDS = ("t", "own_position", "own_heading", "own_velocity")  # (B, ...) per step
    _TARGET_FIELDS = ("target_position", "target_heading")  # (B, N, ...) per step

    def __init__(self, num_envs: int, num_targets: int, config: ColregsConfig | None = None):
        self.config = config or ColregsConfig()
        self.shape = (num_envs, num_targets)
        self.records: list[EncounterRecord] = []
        self._code = np.zeros(self.shape, np.int8)
        self._start = np.zeros(self.shape, np.int64)  # global step index where the open encounter began
        self._history: list[dict[str, np.ndarray]] = []
        self._offset = 0  # global step index of self._history[0]

    @property
    def _step(self) -> int:
        """Global index of the last recorded step."""
        return self._offset + len(self._history) - 1

    def record(
        self,
        t: float | np.ndarray,
        encounter: np.ndarray,
        own_position: np.ndarray,
        own_heading: np.ndarray,
        own_velocity: np.ndarray,
        target_position: np.ndarray,
        target_heading: np.ndarray,
    ) -> list[EncounterRecord]:
        """Store one step and judge the encounters that ended on it.

        Args:
            t: Time (s), scalar or shape ``(B,)``.
            encounter: Latched codes from :class:`~usv_mj.colregs.encounter.EncounterTracker`, shape ``(B, N)``.
            own_position, own_heading, own_velocity: Shapes ``(B, 2)`` (m), ``(B,)`` (rad), ``(B, 2)`` (m/s).
            target_position, target_heading: Shapes ``(B, N, 2)`` (m) and ``(B, N)`` (rad).

        Returns:
            The encounters judged on this step (also appended to :attr:`records`).
        """
        b, n = self.shape
        self._history.append({
            "t": np.broadcast_to(np.asarray(t, float), (b,)).copy(),
            "own_position": np.asarray(own_position, float).copy(),
            "own_heading": np.asarray(own_heading, float).copy(),
            "own_velocity": np.asarray(own_velocity, float).copy(),
            "target_position": np.asarray(target_position, float).copy(),
            "target_heading": np.asarray(target_heading, float).copy(),
        })
        code = np.asarray(encounter, np.int8)
        ended = (self._code != _NONE) & (code != self._code)
        done = self._judge(ended, self._step)
        started = (code != _NONE) & (code != self._code)
        self._start[started] = self._step
        self._code = code.copy()
        self._trim()
        return done

    def finish(self, env_mask: np.ndarray | None = None) -> list[EncounterRecord]:
        """Judge the open encounters of the environments in ``env_mask`` (episode end; all if omitted)."""
        if not self._history:
            return []
        envs = np.ones(self.shape[0], bool) if env_mask is None else np.asarray(env_mask, bool)
        ended = (self._code != _NONE) & envs[:, None]
        done = self._judge(ended, self._step)
        self._code[ended] = _NONE
        self._trim()
        return done

    def passed(self) -> np.ndarray:
        """One bool per judged, applicable encounter."""
        return np.array([r.result.passed for r in self.records if r.result.verdict != Verdict.NOT_APPLICABLE],
                        bool)

    def compliance_rate(self) -> tuple[float, float, float]:
        """CCR over the judged encounters with its 95 % Wilson interval, see ``colregs_compliance_rate``."""
        return colregs_compliance_rate(self.passed())

    def _judge(self, ended: np.ndarray, last: int) -> list[EncounterRecord]:
        """Judge the encounters marked in ``ended`` over their steps ``[start, last]``, batched."""
        envs, targets = np.nonzero(ended)
        if envs.size == 0:
            return []
        first = int(self._start[ended].min())
        rows = self._history[first - self._offset: last - self._offset + 1]
        # (L, K, ...): only the K judged (env, target) pairs of each stored step.
        stack = {k: np.stack([r[k][envs] for r in rows]) for k in self._OWN_FIELDS}
        stack.update({k: np.stack([r[k][envs, targets] for r in rows]) for k in self._TARGET_FIELDS})
        length = len(rows)
        steps = first + np.arange(length)
        valid = steps[None, :] >= self._start[envs, targets][:, None]  # (K, L)
        codes = self._code[envs, targets]
        m = evaluate_compliance(
            codes,
            stack["t"].T,
            stack["own_position"].transpose(1, 0, 2),
            stack["own_heading"].T,
            stack["own_velocity"].transpose(1, 0, 2),
            stack["target_position"].transpose(1, 0, 2),
            stack["target_heading"].T,
            valid=valid,
            config=self.config,
        )
        done = []
        for i, (e, j) in enumerate(zip(envs, targets)):
            verdict = Verdict(int(m.verdict[i]))
            mi = type(m)(*(field[i] for field in m))
            code = int(codes[i])
            result = ComplianceResult(encounter_name(code), verdict == Verdict.PASSED, verdict,
                                      RULES_BY_ENCOUNTER[code], verdict_reason(code, verdict, mi, self.config))
            t_row = stack["t"][:, i]
            start = int(self._start[e, j]) - first
            done.append(EncounterRecord(int(e), int(j), float(t_row[start]), float(t_row[-1]), result))
        self.records.extend(done)
        return done

    def _trim(self) -> None:
        """Drop history no open encounter needs (keeps the last step)."""
        open_ = self._code != _NONE
        keep_from = int(self._start[open_].min()) if open_.any() else self._step
        drop = keep_from - self._offset
        if drop > 0:
            del self._history[:drop]
            self._offset += drop
