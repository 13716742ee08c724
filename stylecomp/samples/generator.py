"""The bundled sample clips: a walk, a sneak, a run and an old man's walk, generated here.

Every clip lives on one 30-joint humanoid (:func:`sample_skeleton`: Y up, facing +Z, the
character's left on +X, centimetres, 170 cm tall) and is a whole number of gait cycles, so
the last frame flows into the first. The clips are built, not keyframed:

* each foot follows a planted-then-swinging trajectory in world space. In stance the foot is
  fixed on the ground while the body moves on at constant speed: it lands on the heel and
  rolls flat about the heel, stays flat, then peels off about the ball of the foot (the
  ``ToeBase`` joint), whose position never moves while it is down. In swing it travels to the
  next footprint on a smooth arc with lift;
* the hips move forward at stride length / cycle time, with vertical bob, lateral sway and
  small pelvic rotations;
* thigh and shin come from analytic two-bone inverse kinematics between the hip joint and the
  ankle target (knee towards the foot's heading, outward for bow legs), the ankle turns the
  foot to its world orientation and the toes stay flat on the ground while the heel is up;
* spine, neck, head, arms and fingers follow smooth periodic angle curves in the gait phase.

Generation is deterministic (no random numbers). This module builds the motions in memory
(:func:`generate`); :mod:`stylecomp.samples` formats them as BVH text, finds the copies the
package carries and writes them (``stylecomp samples``).

Glossary
--------
phase
    gait phase in cycles: 0 is the left heel strike, 0.5 the right one.
duty
    fraction of a cycle a foot is on the ground (above 0.5 walks, below 0.5 runs).
stride
    distance the body travels in one cycle (two steps), centimetres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from stylecomp.core import contacts
from stylecomp.core.errors import StylecompError
from stylecomp.core.motion import Motion, unroll_quaternions
from stylecomp.core.skeleton import Skeleton

SampleName = Literal["walk", "sneak", "run", "oldwalk"]
SAMPLES: tuple[str, ...] = ("walk", "sneak", "run", "oldwalk")
FPS = 30
FRAME_TIME = 1.0 / FPS

_ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
_JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")

# (name, parent, offset in cm) for the left side; the right side mirrors X.
_SPINE = (
    ("Hips", None, (0.0, 96.0, 0.0)),
    ("Spine", "Hips", (0.0, 10.0, 0.0)),
    ("Spine1", "Spine", (0.0, 10.0, 0.0)),
    ("Spine2", "Spine1", (0.0, 12.0, 0.0)),
    ("Neck", "Spine2", (0.0, 16.0, 0.5)),
    ("Head", "Neck", (0.0, 9.0, 1.0)),
)
_ARM = (
    ("Shoulder", "Spine2", (3.0, 12.0, 0.0)),
    ("Arm", "Shoulder", (13.0, 0.0, 0.0)),
    ("ForeArm", "Arm", (28.0, 0.0, 0.0)),
    ("Hand", "ForeArm", (25.0, 0.0, 0.0)),
    ("HandThumb1", "Hand", (2.5, -1.0, 2.5)),
    ("HandThumb2", "HandThumb1", (3.0, 0.0, 1.5)),
    ("HandIndex1", "Hand", (9.0, 0.0, 1.5)),
    ("HandIndex2", "HandIndex1", (4.0, 0.0, 0.0)),
)
_LEG = (
    ("UpLeg", "Hips", (9.0, -6.0, 0.0)),
    ("Leg", "UpLeg", (0.0, -41.0, 0.0)),
    ("Foot", "Leg", (0.0, -41.0, 0.0)),
    ("ToeBase", "Foot", (0.0, -5.5, 13.0)),
)
# End Sites: (joint, offset in cm).
_ENDS = {
    "Head": (0.0, 17.0, 0.0),
    "HandThumb2": (3.0, 0.0, 0.0),
    "HandIndex2": (3.5, 0.0, 0.0),
    "ToeBase": (0.0, 0.0, 6.0),
}

# Foot geometry in the foot's rest frame, relative to the ankle (the Foot joint), cm.
_ANKLE_HEIGHT = 8.0
_HEEL = np.array([0.0, -_ANKLE_HEIGHT, -5.0])  # ground point under the heel
_BALL = np.array(_LEG[3][2])  # the ToeBase joint: the pivot while the heel is up


@dataclass(frozen=True)
class Gait:
    """Parameters of one periodic gait. Lengths in cm, angles in degrees.

    Parameters
    ----------
    cycle_frames : int
        Frames per gait cycle (two steps) at :data:`FPS`.
    cycles : int
        Cycles in the clip.
    stride : float
        Distance travelled per cycle.
    duty : float
        Fraction of the cycle each foot is on the ground.
    hip_height : float
        Mean height of the Hips joint.
    bob : float
        Vertical hip amplitude; highest at mid-stance when walking (``duty > 0.5``), in flight
        when running.
    sway : float
        Lateral hip amplitude, towards the stance foot.
    step_width : float
        Distance between the left and right footprints' centre lines.
    toe_out : float
        Outward yaw of each foot.
    knee_out : float
        Extra outward yaw of the knee direction (bow legs).
    lift : float
        Peak height the ankle rises above its straight path in swing.
    lift_peak : float
        Fraction of the swing at which the lift peaks (0.5 symmetric; lower kicks up early).
    heel_strike, toe_off : float
        Foot pitch at landing (toes up) and at lift-off (heel up).
    heel_roll, toe_roll : float
        Fractions of stance spent rolling onto the foot from the heel and off it onto the toes.
    foot_reach : float
        How far ahead of the hip joint the ankle is at mid-stance.
    pelvis_tilt, pelvis_yaw, pelvis_roll : float
        Constant forward tilt, and amplitudes of pelvic rotation and obliquity.
    spine_bend : float
        Total forward bend of Spine, Spine1 and Spine2.
    spine_bounce : float
        Amplitude of the spine's extra bend at twice the step frequency.
    thorax_yaw : float
        Amplitude of the shoulders' counter-rotation against the pelvis.
    neck_bend, head_bend : float
        Forward bend of the neck and of the head (negative looks up).
    clavicle_lift, clavicle_forward : float
        Shoulder shrug and protraction.
    arm_down : float
        Upper arm angle below the T-pose horizontal.
    arm_forward, arm_swing : float
        Mean shoulder flexion (forward, measured from the vertical: the trunk's lean is
        added for it) and its swing amplitude, opposite to the legs.
    elbow, elbow_swing : float
        Mean elbow flexion and its amplitude (more bent when the arm is forward).
    pronation : float
        Forearm twist turning the palm from facing the body towards facing down.
    wrist, finger_curl : float
        Wrist flexion towards the palm and finger curl.
    tremor_hz, tremor : float
        Frequency and amplitude of a hand and forearm tremor (0 for none); the frequency is
        rounded to a whole number of periods per cycle so the clip still loops.
    """

    cycle_frames: int
    cycles: int
    stride: float
    duty: float
    hip_height: float
    bob: float
    sway: float
    step_width: float
    toe_out: float
    knee_out: float
    lift: float
    lift_peak: float
    heel_strike: float
    toe_off: float
    heel_roll: float
    toe_roll: float
    foot_reach: float
    pelvis_tilt: float
    pelvis_yaw: float
    pelvis_roll: float
    spine_bend: float
    spine_bounce: float
    thorax_yaw: float
    neck_bend: float
    head_bend: float
    clavicle_lift: float
    clavicle_forward: float
    arm_down: float
    arm_forward: float
    arm_swing: float
    elbow: float
    elbow_swing: float
    pronation: float
    wrist: float
    finger_curl: float
    tremor_hz: float = 0.0
    tremor: float = 0.0

    @property
    def num_frames(self) -> int:
        return self.cycle_frames * self.cycles

    @property
    def cycle_time(self) -> float:
        """Seconds per cycle."""
        return self.cycle_frames * FRAME_TIME


GAITS: dict[str, Gait] = {
    "walk": Gait(
        cycle_frames=33,
        cycles=4,
        stride=128.0,
        duty=0.61,
        hip_height=91.0,
        bob=2.5,
        sway=2.0,
        step_width=14.0,
        toe_out=6.0,
        knee_out=0.0,
        lift=5.0,
        lift_peak=0.4,
        heel_strike=18.0,
        toe_off=35.0,
        heel_roll=0.15,
        toe_roll=0.4,
        foot_reach=-6.0,
        pelvis_tilt=4.0,
        pelvis_yaw=5.0,
        pelvis_roll=3.0,
        spine_bend=2.0,
        spine_bounce=0.5,
        thorax_yaw=4.0,
        neck_bend=-2.0,
        head_bend=0.0,
        clavicle_lift=0.0,
        clavicle_forward=0.0,
        arm_down=78.0,
        arm_forward=4.0,
        arm_swing=16.0,
        elbow=18.0,
        elbow_swing=8.0,
        pronation=0.0,
        wrist=8.0,
        finger_curl=15.0,
    ),
    "sneak": Gait(
        cycle_frames=51,
        cycles=3,
        stride=88.0,
        duty=0.7,
        hip_height=80.5,
        bob=1.2,
        sway=3.0,
        step_width=18.0,
        toe_out=8.0,
        knee_out=8.0,
        lift=3.0,
        lift_peak=0.4,
        heel_strike=6.0,
        toe_off=22.0,
        heel_roll=0.1,
        toe_roll=0.35,
        foot_reach=-2.0,
        pelvis_tilt=14.0,
        pelvis_yaw=6.0,
        pelvis_roll=2.0,
        spine_bend=26.0,
        spine_bounce=1.0,
        thorax_yaw=5.0,
        neck_bend=-14.0,
        head_bend=-12.0,
        clavicle_lift=10.0,
        clavicle_forward=12.0,
        arm_down=72.0,
        arm_forward=40.0,
        arm_swing=8.0,
        elbow=100.0,
        elbow_swing=8.0,
        pronation=70.0,
        wrist=45.0,
        finger_curl=30.0,
    ),
    "run": Gait(
        cycle_frames=21,
        cycles=7,
        stride=220.0,
        duty=0.32,
        hip_height=88.0,
        bob=3.0,
        sway=1.5,
        step_width=8.0,
        toe_out=4.0,
        knee_out=0.0,
        lift=4.0,
        lift_peak=0.4,
        heel_strike=4.0,
        toe_off=32.0,
        heel_roll=0.1,
        toe_roll=0.45,
        foot_reach=-8.0,
        pelvis_tilt=10.0,
        pelvis_yaw=8.0,
        pelvis_roll=4.0,
        spine_bend=12.0,
        spine_bounce=1.5,
        thorax_yaw=8.0,
        neck_bend=-6.0,
        head_bend=-4.0,
        clavicle_lift=4.0,
        clavicle_forward=4.0,
        arm_down=75.0,
        arm_forward=0.0,
        arm_swing=36.0,
        elbow=90.0,
        elbow_swing=14.0,
        pronation=0.0,
        wrist=10.0,
        finger_curl=55.0,
    ),
    "oldwalk": Gait(
        cycle_frames=42,
        cycles=3,
        stride=78.0,
        duty=0.68,
        hip_height=87.5,
        bob=1.0,
        sway=3.5,
        step_width=20.0,
        toe_out=12.0,
        knee_out=30.0,
        lift=3.5,
        lift_peak=0.5,
        heel_strike=8.0,
        toe_off=18.0,
        heel_roll=0.12,
        toe_roll=0.3,
        foot_reach=0.0,
        pelvis_tilt=5.0,
        pelvis_yaw=3.0,
        pelvis_roll=2.0,
        spine_bend=30.0,
        spine_bounce=0.5,
        thorax_yaw=2.0,
        neck_bend=12.0,
        head_bend=-34.0,
        clavicle_lift=2.0,
        clavicle_forward=8.0,
        arm_down=78.0,
        arm_forward=0.0,
        arm_swing=6.0,
        elbow=25.0,
        elbow_swing=4.0,
        pronation=0.0,
        wrist=15.0,
        finger_curl=35.0,
        tremor_hz=5.0,
        tremor=7.0,
    ),
}


# ---------------------------------------------------------------------------- skeleton
def _joint_table() -> list[tuple[str, str | None, tuple[float, float, float]]]:
    """Every joint as (name, parent name, offset), parents first."""
    table = list(_SPINE)
    for part in (_ARM, _LEG):
        for side, sign in (("Left", 1.0), ("Right", -1.0)):
            for name, parent, (x, y, z) in part:
                parent_name = parent if parent in {"Hips", "Spine2"} else side + parent
                # + 0.0 keeps a mirrored zero from being written as -0.0.
                table.append((side + name, parent_name, (sign * x + 0.0, y, z)))
    return table


def sample_skeleton() -> Skeleton:
    """The humanoid every sample is on: 30 joints, Y up, facing +Z, centimetres.

    The rest pose is a T-pose standing on the ground (heels at ``y = 0``), 170 cm from heel
    to the top of the head. Hips has six channels (``Xposition Yposition Zposition
    Zrotation Xrotation Yrotation``), every other joint ``Zrotation Xrotation Yrotation``.
    """
    table = _joint_table()
    names = [name for name, _, _ in table]
    parents = [-1 if parent is None else names.index(parent) for _, parent, _ in table]
    channels: list[tuple[str, ...]] = [_ROOT_CHANNELS] + [_JOINT_CHANNELS] * (len(names) - 1)
    end_parents: list[int] = []
    end_offsets: list[tuple[float, float, float]] = []
    for name in names:
        base = name.removeprefix("Left").removeprefix("Right")
        if base in _ENDS:
            x, y, z = _ENDS[base]
            end_parents.append(names.index(name))
            end_offsets.append((-x + 0.0 if name.startswith("Right") else x, y, z))
    return Skeleton(
        names,
        np.asarray(parents, dtype=np.intp),
        np.asarray([o for _, _, o in table], dtype=np.float64),
        channels,
        np.asarray(end_parents, dtype=np.intp),
        np.asarray(end_offsets, dtype=np.float64).reshape(-1, 3),
    )


# ------------------------------------------------------------------------- small tools
def _ease(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk ease from 0 to 1 on ``u`` in [0, 1]: zero velocity and acceleration at
    both ends, so segments joined with it are smooth."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


def _rot(axis: str, degrees: np.ndarray | float) -> Rotation:
    """Rotations about one axis: one per entry of ``degrees`` (F,), or one for a scalar."""
    degrees = np.asarray(degrees, dtype=np.float64)
    return Rotation.from_euler(axis, degrees[..., None], degrees=True)


def _mirror(r: Rotation) -> Rotation:
    """The left-right mirror image of rotations (reflection through the YZ plane).

    A rotation vector is a pseudovector: reflecting X keeps its X part and negates Y and Z.
    """
    q = r.as_quat()
    return Rotation.from_quat(q * np.array([1.0, -1.0, -1.0, 1.0]))


def _wave(phase: np.ndarray, harmonic: float = 1.0, shift: float = 0.0) -> np.ndarray:
    """``cos(2 pi harmonic (phase - shift))``: a unit oscillation in the gait phase."""
    return np.cos(2.0 * np.pi * harmonic * (phase - shift))


def _trunk_lean(g: Gait) -> float:
    """Mean forward lean of the thorax from vertical, degrees (pelvis tilt plus spine bend)."""
    return g.pelvis_tilt + g.spine_bend


# --------------------------------------------------------------------------- pelvis
def _highest_phase(g: Gait) -> float:
    """Phase at which the hips are highest: mid-stance when walking, mid-flight when running."""
    return g.duty / 2.0 if g.duty > 0.5 else g.duty / 2.0 + 0.25


def _pelvis(g: Gait, phase: np.ndarray) -> tuple[np.ndarray, Rotation]:
    """World position (F, 3) in cm and rotation of the Hips joint."""
    pos = np.stack(
        [
            g.sway * _wave(phase, 1.0, g.duty / 2.0),
            g.hip_height + g.bob * _wave(phase, 2.0, _highest_phase(g)),
            g.stride * phase,
        ],
        axis=-1,
    )
    # Yaw brings the left hip forward at the left heel strike; the swing side drops (roll).
    yaw = -g.pelvis_yaw * _wave(phase)
    roll = g.pelvis_roll * _wave(phase, 1.0, g.duty / 2.0)
    tilt = np.full_like(phase, g.pelvis_tilt)
    return pos, Rotation.from_euler("YXZ", np.stack([yaw, tilt, roll], axis=-1), degrees=True)


# ----------------------------------------------------------------------------- feet
def _foot_rotation(yaw: float, pitch: np.ndarray) -> Rotation:
    """World foot rotation: heading ``yaw`` and ``pitch`` (positive lifts the toes), degrees."""
    return _rot("Y", np.full_like(pitch, yaw)) * _rot("X", -pitch)


def _footprint(g: Gait, side: float, offset: float, step: np.ndarray) -> np.ndarray:
    """World position (N, 3) of the ToeBase joint while foot ``side`` is down for ``step``."""
    mid_stance = step + g.duty / 2.0 + offset
    ankle = np.stack(
        [
            np.full_like(mid_stance, side * g.step_width / 2.0),
            np.full_like(mid_stance, _ANKLE_HEIGHT),
            g.stride * mid_stance + g.foot_reach,
        ],
        axis=-1,
    )
    return ankle + _rot("Y", side * g.toe_out).apply(_BALL)


def _foot(
    g: Gait, side: float, phase: np.ndarray, hip: np.ndarray, leg: float
) -> tuple[np.ndarray, Rotation, np.ndarray]:
    """Ankle target (F, 3), world foot rotation, and toe pitch (F,) of one foot.

    ``side`` is +1 for the left foot (heel strike at phase 0), -1 for the right (phase 0.5);
    ``hip`` (F, 3) is that side's hip joint and ``leg`` the thigh plus shin length, cm.
    """
    offset = 0.0 if side > 0 else 0.5
    step = np.floor(phase - offset)
    local = phase - offset - step
    stance = local < g.duty
    s = np.where(stance, local / g.duty, 0.0)  # progress through the stance
    u = np.where(stance, 0.0, (local - g.duty) / (1.0 - g.duty))  # through the swing
    on_heel = stance & (s < g.heel_roll)
    pitch = _foot_pitch(g, stance, on_heel, s, u)
    yaw = side * g.toe_out
    rotation = _foot_rotation(yaw, pitch)

    ball = _footprint(g, side, offset, step)
    heel = ball + _rot("Y", yaw).apply(_HEEL - _BALL)
    ankle_stance = np.where(on_heel[:, None], heel + rotation.apply(-_HEEL), ball + rotation.apply(-_BALL))
    lift_off = ball + _foot_rotation(yaw, np.full_like(u, -g.toe_off)).apply(-_BALL)
    next_heel = _footprint(g, side, offset, step + 1) + _rot("Y", yaw).apply(_HEEL - _BALL)
    landing = next_heel + _foot_rotation(yaw, np.full_like(u, g.heel_strike)).apply(-_HEEL)
    ankle_swing = lift_off + (landing - lift_off) * _ease(u)[:, None]
    ankle_swing[:, 1] += _lift(g, u)
    ankle_swing[:, 1] = _within_reach(ankle_swing, hip, REACH * leg, np.sin(np.pi * u))
    ankle = np.where(stance[:, None], ankle_stance, ankle_swing)

    # The toes stay flat on the ground while the heel is up, then relax early in the swing.
    toes = np.where(stance, np.minimum(pitch, 0.0), -g.toe_off * (1.0 - _ease(u / 0.35)))
    return ankle, rotation, toes


def _foot_pitch(g: Gait, stance: np.ndarray, on_heel: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Foot pitch (F,) in degrees, positive lifting the toes: heel strike, flat, toe-off, swing.

    Every segment eases in and out, so the pitch is smooth where they meet.
    """
    heel = g.heel_strike * (1.0 - _ease(s / g.heel_roll))
    toe = -g.toe_off * _ease((s - (1.0 - g.toe_roll)) / g.toe_roll)
    # The ankle pulls the toes up early in the swing, for clearance, then sets the heel-strike
    # angle by the landing.
    swing = -g.toe_off * (1.0 - _ease(u / 0.45)) + g.heel_strike * _ease(u)
    return np.where(stance, np.where(on_heel, heel, toe), swing)


REACH = 0.97  # the swing foot stays within this fraction of the leg's length from the hip


def _within_reach(ankle: np.ndarray, hip: np.ndarray, reach: float, window: np.ndarray) -> np.ndarray:
    """Heights (F,) of swing ankles raised where needed to lie within ``reach`` of the hip.

    Early in the swing the hip has moved on while the foot is still behind; late in the
    swing the foot is ahead. A pendulum leg lifts the foot then (the heel kick of a run)
    instead of overstretching, so the height becomes a smooth maximum of the planned one and
    the lowest within reach. ``window`` (F,) is 0 at the swing's ends, where the plain
    maximum keeps the foot continuous with the stance.
    """
    flat = np.square(ankle[:, [0, 2]] - hip[:, [0, 2]]).sum(axis=1)
    lowest = hip[:, 1] - np.sqrt(np.maximum(reach**2 - flat, 0.0))
    planned = ankle[:, 1]
    soft = 2.0 * window  # cm of rounding at the corner of the maximum
    return 0.5 * (planned + lowest + np.sqrt((planned - lowest) ** 2 + soft**2))


def _lift(g: Gait, u: np.ndarray) -> np.ndarray:
    """Swing clearance (F,) in cm: ``sin^2`` over the swing, its peak moved to ``lift_peak``."""
    power = np.log(0.5) / np.log(g.lift_peak)
    return g.lift * np.sin(np.pi * np.clip(u, 0.0, 1.0) ** power) ** 2


# ------------------------------------------------------------------------------- IK
SOFT_REACH = 0.985  # fraction of a limb's length beyond which IK eases off the target


def _soft_reach(dist: np.ndarray, upper: float, lower: float) -> np.ndarray:
    """Distances (F,) the chain reaches towards targets ``dist`` away, cm.

    Up to ``SOFT_REACH`` of the full length it reaches exactly; beyond, a tanh knee keeps the
    knee angle smooth (a hard clip would kink it) and the chain never quite straight.
    """
    full = upper + lower
    ratio = dist / full
    room = 1.0 - SOFT_REACH
    soft = SOFT_REACH + room * np.tanh((ratio - SOFT_REACH) / room)
    ratio = np.where(ratio > SOFT_REACH, soft, ratio)
    return np.clip(ratio * full, abs(upper - lower) + 1e-6, full * (1.0 - 1e-9))


def _bone_frame(direction: np.ndarray, hinge: np.ndarray) -> Rotation:
    """World rotation of a bone whose rest direction is -Y and whose hinge axis is X.

    ``direction`` (F, 3) unit vectors along the bone, ``hinge`` (F, 3) unit vectors normal
    to it; the frame is (hinge, -direction, hinge x -direction).
    """
    y = -direction
    z = np.cross(hinge, y)
    return Rotation.from_matrix(np.stack([hinge, y, z], axis=-1))


def two_bone_ik(
    hip: np.ndarray, ankle: np.ndarray, pole: np.ndarray, upper: float, lower: float
) -> tuple[Rotation, Rotation, np.ndarray]:
    """Two-bone inverse kinematics for a leg: the knee towards ``pole``, the reach eased.

    Parameters
    ----------
    hip, ankle : ndarray of shape (F, 3)
        World positions of the chain's root and of the target for its end, cm.
    pole : ndarray of shape (F, 3)
        Direction the middle joint (knee) should point to.
    upper, lower : float
        Bone lengths, cm. Bones point along -Y at rest and hinge about their X axis.

    Returns
    -------
    upper_rotation, lower_rotation : Rotation
        World rotations of the two bones (F each).
    stretch : ndarray of shape (F,)
        Hip-to-target distance over ``upper + lower``. Above :data:`SOFT_REACH` the chain
        falls short of the target, easing towards straight instead of snapping straight.
    """
    span = ankle - hip
    dist = np.linalg.norm(span, axis=-1)
    axis = span / dist[:, None]
    # Where a leg cannot quite reach, the target comes towards the hip along the same line.
    target = hip + _soft_reach(dist, upper, lower)[:, None] * axis
    bend = pole - np.sum(pole * axis, axis=-1, keepdims=True) * axis
    bend /= np.linalg.norm(bend, axis=-1, keepdims=True)
    hinge = np.cross(bend, axis)
    # The engine's two-bone IK (the one that pins a transfer's feet) bends a chain within its
    # own plane: start from a chain bent towards the pole, in the plane of the pole and the
    # hip-to-target line, and let it bring the ankle onto the target.
    thigh_dir = (axis + bend) / np.sqrt(2.0)
    shin_dir = (axis - bend) / np.sqrt(2.0)
    knee = hip + upper * thigh_dir
    # The chain turns from thigh to shin about -hinge (cross(axis, bend)): that is its side.
    r_hip, r_knee = contacts.two_bone_ik(hip, knee, knee + lower * shin_dir, target, -hinge)
    thigh = Rotation.from_quat(r_hip) * _bone_frame(thigh_dir, hinge)
    shin = Rotation.from_quat(r_knee) * _bone_frame(shin_dir, hinge)
    return thigh, shin, dist / (upper + lower)


# ----------------------------------------------------------------------------- legs
def _legs(
    g: Gait, sk: Skeleton, phase: np.ndarray, root: np.ndarray, hips: Rotation
) -> tuple[dict[str, Rotation], np.ndarray]:
    """Local rotations of both legs, and the largest IK stretch ratio per frame (F,)."""
    local: dict[str, Rotation] = {}
    stretch = np.zeros(len(phase))
    thigh_len = float(np.linalg.norm(sk.offsets[sk.index("LeftLeg")]))
    shin_len = float(np.linalg.norm(sk.offsets[sk.index("LeftFoot")]))
    for prefix, side in (("Left", 1.0), ("Right", -1.0)):
        hip = root + hips.apply(sk.offsets[sk.index(prefix + "UpLeg")])
        ankle, foot, toes = _foot(g, side, phase, hip, thigh_len + shin_len)
        pole_yaw = np.full_like(phase, side * (g.toe_out + g.knee_out))
        pole = _rot("Y", pole_yaw).apply([0.0, 0.0, 1.0])
        thigh, shin, ratio = two_bone_ik(hip, ankle, pole, thigh_len, shin_len)
        local[prefix + "UpLeg"] = hips.inv() * thigh
        local[prefix + "Leg"] = thigh.inv() * shin
        local[prefix + "Foot"] = shin.inv() * foot
        local[prefix + "ToeBase"] = _rot("X", toes)
        stretch = np.maximum(stretch, ratio)
    return local, stretch


# ------------------------------------------------------------------------ upper body
def _spine(g: Gait, phase: np.ndarray) -> dict[str, Rotation]:
    """Local rotations of Spine, Spine1, Spine2, Neck and Head."""
    low = _highest_phase(g) + 0.25
    # Extra bend when the body is lowest (landing), counter-rotation of the shoulders
    # against the pelvis, and a lean away from the pelvis's obliquity to stay level.
    bend = g.spine_bend + g.spine_bounce * _wave(phase, 2.0, low)
    twist = (g.pelvis_yaw + g.thorax_yaw) * _wave(phase)
    roll = -0.9 * g.pelvis_roll * _wave(phase, 1.0, g.duty / 2.0)
    local = {}
    for name, share in (("Spine", 0.3), ("Spine1", 0.35), ("Spine2", 0.35)):
        local[name] = _rot("X", share * bend) * _rot("Y", share * twist) * _rot("Z", share * roll)
    # The head steadies against the thorax's yaw so the gaze stays on the path.
    local["Neck"] = _rot("X", np.full_like(phase, g.neck_bend))
    steady = -0.8 * g.thorax_yaw * _wave(phase)
    local["Head"] = _rot("X", np.full_like(phase, g.head_bend)) * _rot("Y", steady)
    return local


def _tremor(g: Gait, phase: np.ndarray, shift: float) -> np.ndarray:
    """A hand tremor in degrees (F,): ``tremor_hz`` rounded to whole periods per cycle."""
    if g.tremor == 0.0:
        return np.zeros_like(phase)
    periods = max(1.0, round(g.tremor_hz * g.cycle_time))
    # A weaker third harmonic makes the shake less like a pure sine.
    return g.tremor * (
        np.sin(2.0 * np.pi * (periods * phase + shift))
        + 0.25 * np.sin(2.0 * np.pi * (3.0 * periods * phase + 2.0 * shift))
    )


def _left_arm(g: Gait, phase: np.ndarray) -> dict[str, Rotation]:
    """Local rotations of the left arm and hand, ``phase`` already shifted for the side.

    The left arm is forward when the right leg is (phase 0.5). Flexion is measured from the
    vertical: the trunk's lean is added so the arm of a hunched body still hangs down.
    """
    swing = -_wave(phase)
    flex = g.arm_forward + _trunk_lean(g) + g.arm_swing * swing
    elbow = g.elbow + g.elbow_swing * swing + 0.4 * _tremor(g, phase, 0.1)
    shake = _tremor(g, phase, 0.0)
    return {
        "LeftShoulder": _rot("Z", np.full_like(phase, g.clavicle_lift))
        * _rot("Y", np.full_like(phase, -g.clavicle_forward)),
        "LeftArm": _rot("X", -flex) * _rot("Z", np.full_like(phase, -g.arm_down)),
        "LeftForeArm": _rot("Y", -elbow) * _rot("X", g.pronation + 0.6 * shake),
        "LeftHand": _rot("Z", -(g.wrist + shake)),
        "LeftHandThumb1": _rot("Y", np.full_like(phase, -0.3 * g.finger_curl)),
        "LeftHandThumb2": _rot("Y", np.full_like(phase, -0.4 * g.finger_curl)),
        "LeftHandIndex1": _rot("Z", np.full_like(phase, -g.finger_curl)),
        "LeftHandIndex2": _rot("Z", np.full_like(phase, -1.2 * g.finger_curl)),
    }


def _arms(g: Gait, phase: np.ndarray) -> dict[str, Rotation]:
    """Both arms: the right is the mirror image of the left half a cycle later."""
    local = _left_arm(g, phase)
    right = _left_arm(g, phase + 0.5)
    for name, rotation in right.items():
        local["Right" + name.removeprefix("Left")] = _mirror(rotation)
    return local


# ------------------------------------------------------------------------- assembly
def _gait(name: str) -> Gait:
    try:
        return GAITS[name]
    except KeyError:
        choices = ", ".join(SAMPLES)
        raise StylecompError(f"no sample clip named {name!r}; choose from {choices}") from None


def _build(g: Gait) -> tuple[Motion, np.ndarray]:
    """The motion of gait ``g`` and its IK stretch ratio per frame (F,)."""
    sk = sample_skeleton()
    phase = np.arange(g.num_frames) / g.cycle_frames
    root, hips = _pelvis(g, phase)
    legs, stretch = _legs(g, sk, phase, root, hips)
    local = {"Hips": hips, **legs, **_spine(g, phase), **_arms(g, phase)}
    rotations = np.zeros((len(phase), sk.num_joints, 4))
    rotations[..., 3] = 1.0
    for name, rotation in local.items():
        rotations[:, sk.index(name)] = rotation.as_quat()
    translations = np.broadcast_to(sk.offsets, rotations.shape[:2] + (3,)).copy()
    translations[:, 0] = root
    motion = Motion(sk, FRAME_TIME, unroll_quaternions(rotations), translations)
    return motion, stretch


def generate(name: SampleName) -> Motion:
    """The sample clip ``name`` (one of :data:`SAMPLES`), built in memory.

    Returns
    -------
    Motion
        ``GAITS[name].num_frames`` frames at :data:`FPS` on :func:`sample_skeleton`,
        walking along +Z from the origin; positions in centimetres.
    """
    return _build(_gait(name))[0]
