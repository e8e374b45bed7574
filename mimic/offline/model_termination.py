"""Termination of a model-predicted state (docs/offline/README.md §4), from the observation alone.

The simulator ends an episode when a fall body touches the ground or a body moves faster
than 100 (mimic.envs.termination). A predicted observation has no contacts, so the rules are
rebuilt from its numbers (mimic/envs/observation.py layout, y up, ground y = 0):

* body centre height  y_j = root_height + pos_j,y  (the heading rotation keeps y);
* body rotation rows  R_j[y] = (tangent_y, normal_y, (tangent × normal)_y), since
  normal = R·ŷ and tangent = R·x̂;
* a geom of body j at local centre c (relative to the body centre) with local rotation G has
  its lowest point at  y_j + R_j[y]·c − Σ_k |(R_j G)[y, k]|·e_k − r  (the extents e and
  radius r of spheres, capsules and boxes, as termination.GroundClearance);
* fallen if that is below `tolerance` for any geom of a fall body (default: all but the feet);
  invalid if any velocity component exceeds the simulator's limit.

The simulator's fall is a touch during any of the step's physics steps; on the env's stiff
contact (mimic/envs/README.md "Contact") a body that touched rests within millimetres of the
ground, above or below, at the step's end. GROUND_TOLERANCE counts a body within 5 mm: over
600 random-action walk steps it finds 83 % of the falls with 77 % precision (at 0: 62 %, 82 %).
"""

import mujoco
import numpy as np

from mimic.envs import termination
from mimic.envs.observation import unpack_observation

GROUND_TOLERANCE = 0.005  # m


class PredictedTermination:
    def __init__(self, env, tolerance: float = GROUND_TOLERANCE):
        """`env`: a MimicLab humanoid env (unwrapped or not), for its model and fall bodies."""
        base = env.unwrapped
        self.phase = bool(base.phase_input)
        self.tolerance = float(tolerance)
        m = base.model
        body_ids = np.asarray(base.character.body_ids)
        rows, centres, rots, ext, rad = [], [], [], [], []
        for j in base.fall_bodies:
            b = body_ids[j]
            for g in np.flatnonzero(m.geom_bodyid == b):
                if g == getattr(base, "_ground", -1):
                    continue
                kind, size = m.geom_type[g], m.geom_size[g]
                e, r = np.zeros(3), 0.0
                if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                    r = size[0]
                elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                    e[2], r = size[1], size[0]
                elif kind == mujoco.mjtGeom.mjGEOM_BOX:
                    e = size.copy()
                else:
                    raise ValueError(f"geom {g}: only spheres, capsules and boxes")
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, m.geom_quat[g])
                rows.append(j)
                centres.append(m.geom_pos[g] - m.body_ipos[b])  # body frame, from the centre
                rots.append(rot.reshape(3, 3))
                ext.append(e)
                rad.append(r)
        self.body = np.array(rows, dtype=np.int64)
        self.centre = np.array(centres)
        self.rot = np.array(rots)
        self.extent = np.array(ext)
        self.radius = np.array(rad)

    def lowest(self, obs: np.ndarray) -> np.ndarray:
        """Lowest point (m above ground) of the fall bodies' geoms, per observation (...,)."""
        o = unpack_observation(obs, self.phase)
        t, n = o["tangent"][..., self.body, :], o["normal"][..., self.body, :]
        z = np.cross(t, n)
        row_y = np.stack([t[..., 1], n[..., 1], z[..., 1]], axis=-1)  # (..., G, 3) = R[y, :]
        centre_y = o["root_height"][..., None] + o["pos"][..., self.body, 1]
        centre_y = centre_y + np.einsum("...gk,gk->...g", row_y, self.centre)
        axes_y = np.einsum("...gk,gkl->...gl", row_y, self.rot)  # (R G)[y, :]
        below = np.einsum("...gl,gl->...g", np.abs(axes_y), self.extent) + self.radius
        return np.min(centre_y - below, axis=-1)

    def fallen(self, obs: np.ndarray) -> np.ndarray:
        return self.lowest(obs) < self.tolerance

    def invalid(self, obs: np.ndarray) -> np.ndarray:
        o = unpack_observation(obs, self.phase)
        peak = np.maximum(
            np.abs(o["vel"]).max(axis=(-1, -2)), np.abs(o["angvel"]).max(axis=(-1, -2))
        )
        return ~(peak <= termination.VELOCITY_LIMIT)  # NaN counts as invalid

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.fallen(obs) | self.invalid(obs)


def agreement(predicted: np.ndarray, actual: np.ndarray) -> dict[str, float]:
    """Precision and recall of the detector against the simulator's fall flag."""
    predicted, actual = np.asarray(predicted, bool), np.asarray(actual, bool)
    tp = float(np.sum(predicted & actual))
    return {
        "precision": tp / max(float(predicted.sum()), 1.0),
        "recall": tp / max(float(actual.sum()), 1.0),
        "steps": float(len(actual)),
        "falls": float(actual.sum()),
        "detected": float(predicted.sum()),
    }
