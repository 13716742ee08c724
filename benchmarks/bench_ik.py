"""How long positions-to-rotations takes: it runs on every slider release in the editor.

Target: 300 frames x 30 joints in under 10 ms (the CMU clips have 31 joints, Bandai-Namco 22).

Run from the project root::

    python benchmarks/bench_ik.py              # every clip, 15 runs each
    python benchmarks/bench_ik.py --repeat 5

Each clip is cut or looped to 300 frames. The targets are the clip's own positions after every
joint below the hips turned by a random 10 degrees (a pose the bones can reach, as an edit
gives). Columns: ``ik`` one ``positions_to_rotations`` call given the translation joint (as a
caller that solves repeatedly passes it): best and median wall time, median CPU time;
``ik+detect`` the same call detecting the translation joint itself (best wall time); ``fk`` one
``forward_kinematics`` of the result, for scale (best wall time); ``error`` the largest
distance between the solved and the target positions over the body height.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from stylecomp.core.ik import positions_to_rotations  # noqa: E402
from stylecomp.core.kinematics import forward_kinematics, world_positions  # noqa: E402
from stylecomp.core.trajectory import body_height, find_translation_joint  # noqa: E402
from stylecomp.io.bvh import load_motion  # noqa: E402

FRAMES = 300


def _loop(motion, frames: int):
    idx = np.arange(frames) % motion.num_frames
    return motion[idx]


def _targets(motion, joint: int, degrees: float = 10.0) -> np.ndarray:
    rng = np.random.default_rng(0)
    f, j = motion.num_frames, motion.skeleton.num_joints
    turn = Rotation.from_rotvec(np.deg2rad(degrees) * rng.normal(size=(f * j, 3)) / np.sqrt(3))
    rot = (Rotation.from_quat(motion.rotations.reshape(-1, 4)) * turn).as_quat().reshape(f, j, 4)
    rot[:, : joint + 1] = motion.rotations[:, : joint + 1]
    return world_positions(motion.with_arrays(rotations=rot))


def cases():
    if MOCAP.is_dir():
        for path in sorted(MOCAP.glob("*.bvh")):
            yield path.stem, _loop(load_motion(path), FRAMES)
    else:
        from synthetic_bodies import walking

        yield "synthetic walk", walking(frames=FRAMES)


def _times_ms(fn, repeat: int) -> tuple[float, float, float]:
    """Best and median wall time and median CPU time of ``repeat`` calls, ms.

    On a shared machine the best wall time and the CPU time (which leaves out the time the
    process waited for a core) are the steadier figures: other processes only add time.
    """
    fn()
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return 1e3 * min(wall), 1e3 * statistics.median(wall), 1e3 * statistics.median(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    print(
        "| clip | frames | joints | ik best / median / cpu (ms) | ik+detect (ms) | fk (ms) | error / height |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, motion in cases():
        joint = find_translation_joint(motion)
        targets = _targets(motion, joint)
        solved = positions_to_rotations(targets, motion, translation_joint=joint)
        error = np.abs(world_positions(solved) - targets).max() / body_height(motion)
        best, median, cpu = _times_ms(
            lambda: positions_to_rotations(targets, motion, translation_joint=joint), args.repeat
        )
        detect = _times_ms(lambda: positions_to_rotations(targets, motion), args.repeat)[0]
        fk = _times_ms(lambda: forward_kinematics(solved), args.repeat)[0]
        print(
            f"| {name} | {motion.num_frames} | {motion.skeleton.num_joints} "
            f"| {best:.2f} / {median:.2f} / {cpu:.2f} | {detect:.2f} | {fk:.2f} | {error:.1e} |"
        )


if __name__ == "__main__":
    main()
