"""Our (q, v) in the layout of a model parsed without ``<mimic>`` (placo's and TSID's): the tarsus joints independent."""

from __future__ import annotations

import numpy as np


def plain_layout(robot, model):
    """Converter of our (q, v) to the layout of a model that keeps the tarsus joints independent
    (the URDF parsed without ``<mimic>``, as placo and TSID do): ``tarsus = -knee``."""
    nq, nv = model.nq, model.nv
    pairs_q, pairs_v, mimic = [], [], []
    for name in robot.q_index:
        jid = model.getJointId(name)
        pairs_q.append((robot.q_index[name], model.joints[jid].idx_q))
        pairs_v.append((robot.v_index[name], model.joints[jid].idx_v))
    for side in ("left", "right"):
        t = model.joints[model.getJointId(f"{side}_tarsus_joint")]
        mimic.append((robot.q_index[f"{side}_knee"], robot.v_index[f"{side}_knee"], t.idx_q, t.idx_v))
    src_q = np.array([a for a, _ in pairs_q])
    dst_q = np.array([b for _, b in pairs_q])
    src_v = np.array([a for a, _ in pairs_v])
    dst_v = np.array([b for _, b in pairs_v])

    def convert(q, v):
        pq, pv = np.zeros(nq), np.zeros(nv)
        pq[:7], pv[:6] = q[:7], v[:6]
        pq[dst_q], pv[dst_v] = q[src_q], v[src_v]
        for kq, kv, tq, tv in mimic:
            pq[tq], pv[tv] = -q[kq], -v[kv]
        return pq, pv

    return convert
