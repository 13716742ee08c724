"""What a worker does with one job: bytes in, BVH text and the quality report out.

:func:`run_job` is the function the client submits to Dask (or calls itself, in-process). It
takes the two inputs' bytes, never a path, so workers need no file system shared with the
client, and it returns a plain dict: nothing here writes a file. Bad input is an answer, not
an exception (``{"status": "failed", "message": ...}``): Dask's retries are kept for workers
that die, and a clip that cannot be read fails the same way on every worker.
"""

from __future__ import annotations

import sys
import time
import zlib

import numpy as np

from stylecomp.batch.settings import decomposition_kwargs, transfer_kwargs


def pack(data: bytes) -> bytes:
    """Inputs travel zlib-compressed: BVH text shrinks about fourfold, which is that much
    less for the scheduler to hold and the network to carry per job in flight."""
    return zlib.compress(data, 1)


def run_job(base_data: bytes, style_data: bytes, base_name: str, style_name: str, settings: dict) -> dict:
    """Transfer the style of ``style_data`` onto ``base_data``, as ``stylecomp transfer`` does.

    Parameters
    ----------
    base_data, style_data : bytes
        The two BVH files, compressed by :func:`pack`.
    base_name, style_name : str
        How messages name the inputs (the client's paths).
    settings : dict
        Canonical settings (:func:`stylecomp.batch.settings.job_settings`).

    Returns
    -------
    dict
        ``status`` ("ok" or "failed"), ``message`` (the one-line reason of a failure, naming
        the file, else ""), ``worker`` (the Dask worker's address, "local" in-process),
        ``seconds`` (the job's time on the worker), and when ok ``bvh`` (the output's text,
        byte for byte what ``stylecomp transfer`` writes) and ``report`` (its quality report
        with ``headline``, see :func:`headline`).
    """
    start = time.perf_counter()
    answer = {"status": "failed", "message": "", "worker": _worker_address(), "seconds": 0.0}
    try:
        answer.update(
            _transfer(
                zlib.decompress(base_data), zlib.decompress(style_data), base_name, style_name, settings
            )
        )
        answer["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - every failure becomes this job's one line
        answer["message"] = failure_message(exc, base_name, style_name)
    answer["seconds"] = time.perf_counter() - start
    return answer


def _transfer(base_data: bytes, style_data: bytes, base_name: str, style_name: str, settings: dict) -> dict:
    from stylecomp.core.decompose import StyleDecomposition
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings
    from stylecomp.core.reference import describe, reference_frames, with_reference
    from stylecomp.io.bvh import BVHFile, format_bvh, parse_bvh
    from stylecomp.retarget.solve import style_onto_base
    from stylecomp.retarget.up import resolve_up

    base_file, style_file = parse_bvh(base_data, base_name), parse_bvh(style_data, style_name)
    whole_base, style = base_file.to_motion(), style_file.to_motion()
    # As ``stylecomp transfer``: a reference pose before the motion is left out (and the
    # base's written back at the front of the result).
    lead_base, lead_style = reference_frames(whole_base), reference_frames(style)
    base, style = whole_base[lead_base:], style[lead_style:]
    # As ``stylecomp transfer``: each clip's up axis found from its body unless the settings
    # name one; a style clip on another skeleton is put onto the base's first.
    options = decomposition_kwargs(settings)
    options["up"] = resolve_up(settings["up"], base)
    style, retargeted = style_onto_base(base, style, options["up"], resolve_up(settings["up"], style))
    transfer = TransferSettings(**transfer_kwargs(settings))
    if retargeted is not None:
        joints = set(base.skeleton.names)
        transfer.keep_base = [n for n in retargeted.free if n in joints] or None
    decomp = StyleDecomposition(**options).fit(base, style)
    result = with_reference(LiveTransfer(decomp, transfer).result(), whole_base, lead_base, base_name)
    if lead_style:
        result.report["notes"].append(describe(lead_style, style_name))
    motion = result.motion
    # As ``stylecomp transfer`` saves: unchanged joints keep the base file's own angles.
    same_timing = motion.num_frames == base_file.num_frames and motion.frame_time == base_file.frame_time
    text = format_bvh(
        BVHFile(
            motion.skeleton, motion.frame_time, motion.to_channels(base_file.values if same_timing else None)
        )
    )
    report = result.report
    report["headline"] = headline(report, motion[lead_base:], decomp.motion_a_, decomp.motion_b_)
    return {"bvh": text, "report": report}


def failure_message(exc: BaseException, base_name: str, style_name: str) -> str:
    """One line: the reason, naming the file. Errors of one input (a BVH error, a file that
    cannot be read) name it themselves; others concern the pair and are prefixed with it."""
    from stylecomp.core.errors import StylecompError

    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        return f"{exc.filename}: {exc.strerror or text}"
    if text.startswith((base_name + ":", style_name + ":")):
        return text
    if not isinstance(exc, StylecompError):
        text = f"internal error ({type(exc).__name__}): {text}"
    return f"{base_name} <- {style_name}: {text}"


def _worker_address() -> str:
    # Only a process that Dask started has distributed imported; importing it here would cost
    # the in-process runs a second of start-up for nothing.
    if "distributed" in sys.modules:
        try:
            from distributed import get_worker

            return get_worker().address
        except ValueError:  # distributed imported, but this is not a worker (the client itself)
            pass
    return "local"


# ---------------------------------------------------------------------------- headline figures


def headline(report: dict, result, base, style) -> dict:
    """The figures a batch table shows for a job, from its report and the three motions.

    ``posture_before``/``posture_after``: the base's and the result's posture distance to the
    style (file units; a transfer should shrink it), ``posture_ratio`` after/before;
    ``skating_ratio`` and ``jerk_ratio`` against the base (1 = unchanged); ``bone_error``;
    and the worst joint (:func:`worst_bend`).
    """
    posture = report.get("posture") or {}
    skating = report.get("foot_skating") or {}
    out = {
        "posture_before": posture.get("base_to_style"),
        "posture_after": posture.get("result_to_style"),
        "posture_ratio": posture.get("ratio"),
        "skating_ratio": skating.get("ratio"),
        "jerk_ratio": (report.get("jerk") or {}).get("ratio"),
        "bone_error": (report.get("bone_length") or {}).get("max_relative_error"),
    }
    out.update(worst_bend(result, base, style))
    return out


def bends(motion) -> tuple[list[str], np.ndarray]:
    """The largest bend of every joint over the clip, in degrees: the angle between the bone
    into the joint and its longest child bone (0 = straight on). Joints without a parent bone
    or a child (or with zero-length ones) are left out.

    Returns
    -------
    names : list of str
    degrees : ndarray, shape (len(names),)
    """
    from stylecomp.core.kinematics import point_parents, world_positions

    sk = motion.skeleton
    points = world_positions(motion, end_sites=True)
    parents = point_parents(sk)
    if not len(points):
        return [], np.zeros(0)
    rest = points[0]
    length = np.linalg.norm(rest - rest[np.maximum(parents, 0)], axis=-1)
    length[parents < 0] = 0.0
    tiny = 1e-6 * max(float(length.max()), 1e-12)
    names, rows = [], []
    for j in range(sk.num_joints):
        p = parents[j]
        kids = np.flatnonzero((parents == j) & (length > tiny))
        if p < 0 or length[j] <= tiny or len(kids) == 0:
            continue
        child = kids[np.argmax(length[kids])]
        u = points[:, j] - points[:, p]
        v = points[:, child] - points[:, j]
        cos = np.einsum("fc,fc->f", u, v) / np.maximum(
            np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-300
        )
        names.append(sk.names[j])
        rows.append(float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max()))
    return names, np.array(rows)


def worst_bend(result, base, style) -> dict:
    """The joint whose largest bend in the result most exceeds its largest in either input.

    ``worst_joint`` (name or None), ``worst_joint_bend`` (its largest bend in the result,
    degrees) and ``worst_joint_inputs`` (its largest in the base or the style): a joint that
    folds far past anything either clip does is what an animator sees first.
    """
    names, got = bends(result)
    if not names:
        return {"worst_joint": None, "worst_joint_bend": None, "worst_joint_inputs": None}
    limit = dict(zip(*bends(base)))
    for name, value in zip(*bends(style)):
        limit[name] = max(limit.get(name, 0.0), value)
    inputs = np.array([limit.get(n, 0.0) for n in names])
    i = int(np.argmax(got - inputs))
    return {
        "worst_joint": names[i],
        "worst_joint_bend": float(got[i]),
        "worst_joint_inputs": float(inputs[i]),
    }
