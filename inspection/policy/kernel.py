"""Kernel geometric memory (paper: Object-Centered Reveal Calibration, Eqs. record_kernel,
geometry_prediction, geometry_correction).

Each geometric record i carries its claim c_i, role q_i, counterfactual family f_i, displacement
(Delta psi_i, Delta theta_i) in radians, quality Q_i, weight w_i (transfer x label confidence x
stability x importance / records of the transition), helpful flag (y^g_i > 0) and signed gain y^g_i.

For a query (c, q, f, displacement, Q) the kernel weight is (Eq. record_kernel)
``k_i = exp(-dist_i^2 / 2) s_i r_i sqrt(max(0.05, Q) max(0.05, Q_i))`` with

* ``parallax`` kernel: dist_i = (|Delta|_query - |Delta|_i) / 0.75 rad (angular magnitudes),
  ``directional``: dist_i^2 = (dpsi - dpsi_i)^2 / 0.45^2 + (dtheta - dtheta_i)^2 / 0.55^2;
* s_i = 1 for a matched role-and-family pair, 0.35 for either match, 0.08 otherwise, x 1.15 for the
  same claim (the paper's semantic weights);
* r_i = 1 for records of a compatible reference type, ``reference_mismatch`` (0.15) otherwise.
  Choice: a record is compatible when its displacement came from the object-centred calibration
  (Q_i > 0); records with only service-reported angles count as mismatched.

Context-only estimates p_0, mu_0 use the same weights without the geometric factor. Then
(Eq. geometry_prediction) p_g = (n+ + lambda_K p_0)/(n+ + n- + lambda_K), mu_g = (u + lambda_K mu_0)/
(n + lambda_K), and (Eq. geometry_correction) delta = sum_f omega_f [logit p_g - logit p_0 +
lambda_g (mu_g - mu_0) / s_g], A = clip_[0.25,4](exp(lambda_A n/(n + s_0) delta)) with
n = sum_f omega_f n_f; probabilities are clipped to [1e-5, 1 - 1e-5] before logits.

:meth:`GeometricMemory.leave_one_session_out` answers the leave-one-session-out calibration's
question - p_g of a stored record from the records of the *other* sessions - for many records at
once from one memory: the context sums of the held-out session are subtracted per session
(``np.bincount``) and its records masked out of the kernel, instead of building one memory per
held-out session (which made calibration quadratic in the number of sessions).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from protocols import KernelSettingsModel, PolicyRecord

__all__ = ["REVEAL_CLIP", "GeometricMemory", "semantic_weight"]

REVEAL_CLIP = (0.25, 4.0)
_P_CLIP = 1e-5


def semantic_weight(same_role: bool, same_family: bool, same_claim: bool) -> float:
    """s_i: 1 matched role-family pair, 0.35 either, 0.08 neither; x 1.15 same claim."""
    base = 1.0 if (same_role and same_family) else 0.35 if (same_role or same_family) else 0.08
    return base * (1.15 if same_claim else 1.0)


def _logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, _P_CLIP, 1 - _P_CLIP)
    return np.log(p / (1 - p))


@dataclass(frozen=True)
class _Arrays:
    claim: np.ndarray
    role: np.ndarray
    family: np.ndarray
    daz: np.ndarray
    del_: np.ndarray
    quality: np.ndarray
    weight: np.ndarray
    helpful: np.ndarray
    gain: np.ndarray
    calibrated: np.ndarray
    session: np.ndarray  # integer session code per row


class GeometricMemory:
    """The records with a displacement, queried per candidate view (vectorised over candidates)."""

    def __init__(
        self, records: Sequence[PolicyRecord], settings: KernelSettingsModel = KernelSettingsModel()
    ) -> None:
        self.settings = settings
        rows = [
            r
            for r in records
            if r.d_azimuth_rad is not None and r.d_elevation_rad is not None and r.geo_weight > 0
        ]
        self.size = len(rows)
        codes: dict[str, int] = {}
        self._a = _Arrays(
            claim=np.array([r.claim for r in rows], dtype=object),
            role=np.array([r.role for r in rows], dtype=object),
            family=np.array([r.family for r in rows], dtype=object),
            daz=np.array([r.d_azimuth_rad for r in rows], float),
            del_=np.array([r.d_elevation_rad for r in rows], float),
            quality=np.array([r.quality for r in rows], float),
            weight=np.array([r.geo_weight for r in rows], float),
            helpful=np.array([r.signed_gain > 0 for r in rows], bool),
            gain=np.array([r.signed_gain for r in rows], float),
            calibrated=np.array([r.quality > 0 for r in rows], bool),
            session=np.array([codes.setdefault(r.session, len(codes)) for r in rows], dtype=np.int64),
        )
        self._sessions = len(codes)
        self._rows = list(rows)

    @property
    def rows(self) -> list[PolicyRecord]:
        """The stored records (those with a displacement and a geometric weight), in memory order."""
        return self._rows

    def _semantic(self, claim: str, role: str, family: str) -> np.ndarray:
        a = self._a
        same_role, same_family = a.role == role, a.family == family
        base = np.where(same_role & same_family, 1.0, np.where(same_role | same_family, 0.35, 0.08))
        return base * np.where(a.claim == claim, 1.15, 1.0)

    def predict(
        self, claim: str, role: str, family: str, daz: np.ndarray, delv: np.ndarray, quality: float = 1.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
        """(p_g, mu_g, n, helpful mass) per candidate, and the context estimates (p_0, mu_0)."""
        a = self._a
        cfg = self.settings
        k = len(daz)
        if self.size == 0:
            return np.full(k, 0.5), np.zeros(k), np.zeros(k), np.zeros(k), 0.5, 0.0
        base = self._base(claim, role, family)
        n0 = float(base.sum())
        p0 = float((base * a.helpful).sum() / n0) if n0 > 0 else 0.5
        mu0 = float((base * a.gain).sum() / n0) if n0 > 0 else 0.0
        qual = np.sqrt(max(0.05, quality) * np.maximum(0.05, a.quality))
        kern = self._geometric(daz, delv) * (base * qual)[None, :]  # Eq. record_kernel (x w_i)
        n_pos = (kern * a.helpful[None, :]).sum(axis=1)
        n_all = kern.sum(axis=1)
        u = (kern * a.gain[None, :]).sum(axis=1)
        lam = cfg.prior_strength
        p_g = (n_pos + lam * p0) / (n_all + lam)  # Eq. geometry_prediction
        mu_g = (u + lam * mu0) / (n_all + lam)
        return p_g, mu_g, n_all, n_pos, p0, mu0

    def _base(self, claim: str, role: str, family: str) -> np.ndarray:
        """s_i w_i r_i per stored record (the context part of Eq. record_kernel)."""
        a = self._a
        base = self._semantic(claim, role, family) * a.weight
        return base * np.where(a.calibrated, 1.0, self.settings.reference_mismatch)  # r_i

    def _geometric(self, daz: np.ndarray, delv: np.ndarray) -> np.ndarray:
        """exp(-dist^2 / 2) between K queries and the stored records, (K, N) (Eq. record_kernel)."""
        cfg, a = self.settings, self._a
        if cfg.kind == "parallax":
            mag_q = np.hypot(daz, delv)[:, None]
            mag_i = np.hypot(a.daz, a.del_)[None, :]
            dist2 = ((mag_q - mag_i) / cfg.parallax_bandwidth_rad) ** 2
        else:
            dist2 = ((daz[:, None] - a.daz[None, :]) / cfg.azimuth_bandwidth_rad) ** 2 + (
                (delv[:, None] - a.del_[None, :]) / cfg.elevation_bandwidth_rad
            ) ** 2
        return np.exp(-dist2 / 2.0)

    def leave_one_session_out(
        self, claim: str, role: str, family: str, rows: np.ndarray, chunk: int = 512
    ) -> np.ndarray:
        """p_g of the stored records ``rows`` (indices into :attr:`rows`), each at its own displacement
        and quality, from a memory of the other sessions' records only (Eq. geometry_prediction) -
        the same numbers as :meth:`predict` on a memory built without the record's session."""
        cfg, a = self.settings, self._a
        rows = np.asarray(rows, dtype=np.int64)
        base = self._base(claim, role, family)
        sess = a.session
        n_s = np.bincount(sess, weights=base, minlength=self._sessions)
        pos_s = np.bincount(sess, weights=base * a.helpful, minlength=self._sessions)
        out = np.empty(len(rows))
        lam = cfg.prior_strength
        q_all = np.sqrt(np.maximum(0.05, a.quality))
        for lo in range(0, len(rows), chunk):
            idx = rows[lo : lo + chunk]
            s_q = sess[idx]
            n0 = n_s.sum() - n_s[s_q]
            with np.errstate(invalid="ignore", divide="ignore"):
                p0 = np.where(n0 > 0, (pos_s.sum() - pos_s[s_q]) / np.where(n0 > 0, n0, 1.0), 0.5)
            kern = self._geometric(a.daz[idx], a.del_[idx]) * (base * q_all)[None, :]
            kern *= q_all[idx][:, None] * (s_q[:, None] != sess[None, :])  # other sessions only
            n_pos = (kern * a.helpful[None, :]).sum(axis=1)
            n_all = kern.sum(axis=1)
            out[lo : lo + chunk] = (n_pos + lam * p0) / (n_all + lam)  # Eq. geometry_prediction
        return out

    def correction(
        self,
        claim: str,
        role: str,
        family_weights: Mapping[str, float],
        daz: np.ndarray,
        delv: np.ndarray,
        quality: float = 1.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(A_{t,k}(q), n_{t,k}) of Eq. geometry_correction for K candidates."""
        cfg = self.settings
        daz, delv = np.asarray(daz, float).ravel(), np.asarray(delv, float).ravel()
        k = len(daz)
        weights = {f: float(w) for f, w in family_weights.items() if w > 0}
        total = sum(weights.values())
        if self.size == 0 or total <= 0:
            return np.ones(k), np.zeros(k)
        delta = np.zeros(k)
        n = np.zeros(k)
        for f, w in weights.items():
            omega = w / total
            p_g, mu_g, n_f, _, p0, mu0 = self.predict(claim, role, f, daz, delv, quality)
            delta += omega * (_logit(p_g) - _logit(np.array(p0)) + cfg.lambda_g * (mu_g - mu0) / cfg.s_g)
            n += omega * n_f
        a = np.exp(cfg.lambda_a * n / (n + cfg.s0) * delta)
        return np.clip(a, *REVEAL_CLIP), n
