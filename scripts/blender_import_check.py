"""Check that Blender's own BVH importer reads files stylecomp wrote as stylecomp means them.

Run with the project's Python; it starts Blender in the background on itself::

    python scripts/blender_import_check.py OUT1.bvh [OUT2.bvh ...] [--blender blender]

For each file, Blender imports it (Y up, scale 1, native rotation modes) and reports the world
position of every bone's head on a few frames; those are compared with stylecomp's forward
kinematics of the same file. Debian's package ``blender`` is enough (no display needed).
"""

from __future__ import annotations

import json
import sys

FRAMES = (1, 10, 40)  # Blender frames; Blender's frame 1 is the file's first frame
MARK = "STYLECOMP-BLENDER-JSON "


def _inside_blender(paths: list[str]) -> None:
    import builtins

    import bpy

    # Blender 3.4's importer opens files with mode "rU", which Python 3.11 removed.
    real_open = builtins.open
    builtins.open = lambda f, mode="r", *a, **k: real_open(f, mode.replace("U", ""), *a, **k)
    out = {}
    for path in paths:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_anim.bvh(
            filepath=path, global_scale=1.0, rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y"
        )
        arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
        frames = {}
        for f in FRAMES:
            bpy.context.scene.frame_set(f)
            frames[f] = {b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones}
        out[path] = frames
    print(MARK + json.dumps(out))


def main(argv: list[str]) -> int:
    import argparse
    import subprocess

    import numpy as np

    from stylecomp.core.kinematics import world_positions
    from stylecomp.io.bvh import load_motion

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+")
    parser.add_argument("--blender", default="blender")
    args = parser.parse_args(argv)
    proc = subprocess.run(
        [args.blender, "-b", "--factory-startup", "--python", __file__, "--", *args.files],
        capture_output=True,
        text=True,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith(MARK)]
    if not lines:
        print(proc.stdout[-2000:], proc.stderr[-2000:], file=sys.stderr)
        return 1
    ok = True
    for path, frames in json.loads(lines[0][len(MARK) :]).items():
        motion = load_motion(path)
        ours = world_positions(motion)
        height = np.ptp(ours[0, :, 1])
        names = motion.skeleton.names
        worst = 0.0
        for f, bones in frames.items():
            frame = min(int(f) - 1, motion.num_frames - 1)
            if set(bones) != set(names):
                print(f"{path}: Blender made bones {sorted(set(bones) ^ set(names))} differ")
                ok = False
                continue
            for name, (x, y, z) in bones.items():
                theirs = np.array([x, z, -y])  # Blender's Z up back to the file's Y up
                worst = max(worst, float(np.abs(ours[frame, names.index(name)] - theirs).max()))
        good = worst <= 1e-5 * height  # Blender works in float32
        ok &= good
        print(
            f"{'ok  ' if good else 'FAIL'} {path}: {len(names)} joints, frames {list(frames)}, "
            f"largest difference {worst:.2e} ({worst / height:.1e} of the body height)"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    try:
        import bpy  # noqa: F401  (present only inside Blender)
    except ImportError:
        sys.exit(main(sys.argv[1:]))
    _inside_blender(sys.argv[sys.argv.index("--") + 1 :])
