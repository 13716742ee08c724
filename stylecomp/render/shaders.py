"""GLSL 3.30 sources of the renderer's programs.

Bones and joints are instanced: the vertex shader reads the skeleton's points from a
``(P, 1)`` RGB32F texture by index (``texelFetch``), so a new frame uploads ``P`` points and
nothing else. The same vertex code, compiled with ``SHADOW`` defined, flattens the skeleton
onto the floor along the light for a planar shadow.

Everything that is the same for the whole scene (camera, light, floor, colours) is one
``std140`` uniform block, ``Scene``, written once per draw (:data:`SCENE_LAYOUT` gives its
layout); only a skeleton's radius and colour are set per skeleton. Each point also has a
tint, read from a second ``(P, 1)`` texture: left and right sides, joints tinted by how much
a component moves them, foot-contact markers (a bone takes its child point's tint).

The floor fades into the background with distance from the camera's target. Everything on
it (the floor disc, its grid lines, the shadows) computes its colour per vertex and is drawn
opaque: under software GL a per-pixel floor shader with blending cost several times the
skeleton itself, and opaque shadows never double up where they overlap.
"""

VERSION = "#version 330 core\n"

SCENE_BLOCK = "Scene"

# (name, number of floats) in block order; every row is 16 bytes, as std140 lays out a vec3
# followed by a float (or two vec2s), so the block is a plain float32 array.
SCENE_LAYOUT: tuple[tuple[str, int], ...] = (
    ("u_view_proj", 16),
    ("u_eye", 3), ("u_floor_height", 1),
    ("u_light", 3), ("u_floor_extent", 1),
    ("u_g1", 3), ("u_cell", 1),
    ("u_g2", 3), ("u_shadow_strength", 1),
    ("u_up", 3), ("u_taper", 1),
    ("u_background", 3), ("_pad0", 1),
    ("u_floor_colour", 3), ("_pad1", 1),
    ("u_grid_colour", 3), ("_pad2", 1),
    ("u_floor_centre", 2), ("u_grid_origin", 2),
)  # fmt: skip

_SCENE = """
layout(std140) uniform Scene {
    mat4 u_view_proj;
    vec3 u_eye; float u_floor_height;
    vec3 u_light; float u_floor_extent;  // u_light: unit vector towards the light
    vec3 u_g1; float u_cell;             // g1, up, g2: the ground frame
    vec3 u_g2; float u_shadow_strength;
    vec3 u_up; float u_taper;
    vec3 u_background; float _pad0;
    vec3 u_floor_colour; float _pad1;
    vec3 u_grid_colour; float _pad2;
    vec2 u_floor_centre; vec2 u_grid_origin;
};
float floor_fade(vec2 g) {
    float r = length(g - u_floor_centre) / u_floor_extent;
    return 1.0 - smoothstep(0.3, 1.0, r);
}
vec3 ground_point(vec2 g) {
    return u_g1 * g.x + u_g2 * g.y + u_up * u_floor_height;
}
"""

_FETCH = """
uniform sampler2D u_points;
vec3 fetch_point(int i) { return texelFetch(u_points, ivec2(i, 0), 0).xyz; }
#ifndef SHADOW
uniform sampler2D u_tints;  // (P, 1) RGB: every point's colour (a bone takes its child's)
vec3 fetch_tint(int i) { return texelFetch(u_tints, ivec2(i, 0), 0).rgb; }
#endif
"""

# Flattens a point onto the floor along the light, and colours it as shaded floor.
_SHADOW_POINT = """
out vec3 v_colour;
vec3 shadow_point(vec3 p) {
    vec3 q = p - ((dot(p, u_up) - u_floor_height) / dot(u_light, u_up)) * u_light;
    vec2 g = vec2(dot(q, u_g1), dot(q, u_g2));
    v_colour = mix(u_background, u_floor_colour * (1.0 - u_shadow_strength), floor_fade(g));
    return q;
}
"""

BONE_VERTEX = """
uniform float u_radius;
in vec3 in_pos;
in vec3 in_normal;
in ivec2 in_bone;  // (child, parent) point indices
#ifndef SHADOW
out vec3 v_world;
out vec3 v_normal;
out vec3 v_tint;
#endif
void main() {
#ifndef SHADOW
    v_tint = fetch_tint(in_bone.x);
#endif
    vec3 a = fetch_point(in_bone.y);
    vec3 b = fetch_point(in_bone.x);
    vec3 d = b - a;
    float len = length(d);
    if (!(len > 1e-6 * u_radius)) {
        // A bone of zero length on this frame (or a NaN point): a degenerate triangle, culled.
        gl_Position = vec4(0.0);
#ifdef SHADOW
        v_colour = u_background;
#else
        v_world = a;
        v_normal = u_up;
#endif
        return;
    }
    vec3 w = d / len;
    vec3 helper = abs(w.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(helper, w));
    vec3 v = cross(w, u);
    vec3 radial = u * in_pos.x + v * in_pos.y;
    float r = u_radius * mix(1.0, u_taper, in_pos.z);
    vec3 world = a + radial * r + d * in_pos.z;
#ifdef SHADOW
    world = shadow_point(world);
#else
    // A cone's normal leans towards its narrow end by the slope of its side.
    v_normal = normalize(radial + w * (u_radius * (1.0 - u_taper) / len));
    v_world = world;
#endif
    gl_Position = u_view_proj * vec4(world, 1.0);
}
"""

JOINT_VERTEX = """
uniform float u_radius;
in vec3 in_pos;
in int in_index;
in float in_scale;
#ifndef SHADOW
out vec3 v_world;
out vec3 v_normal;
out vec3 v_tint;
#endif
void main() {
#ifndef SHADOW
    v_tint = fetch_tint(in_index);
#endif
    vec3 world = fetch_point(in_index) + in_pos * (u_radius * in_scale);
#ifdef SHADOW
    world = shadow_point(world);
#else
    v_world = world;
    v_normal = in_pos;
#endif
    gl_Position = u_view_proj * vec4(world, 1.0);
}
"""

LIT_FRAGMENT = """
uniform vec4 u_colour;  // its alpha: a ghost is translucent
in vec3 v_world;
in vec3 v_normal;
in vec3 v_tint;
out vec4 f_colour;
void main() {
    vec3 n = normalize(v_normal);
    vec3 view = normalize(u_eye - v_world);
    float key = max(dot(n, u_light), 0.0);
    float fill = max(dot(n, view), 0.0);
    // Sky above, floor below: a hemisphere ambient keeps the unlit side from going flat.
    float hemi = 0.5 + 0.5 * dot(n, u_up);
    vec3 ambient = mix(vec3(0.16), vec3(0.36), hemi);
    vec3 h = normalize(u_light + view);
    float spec = key > 0.0 ? 0.18 * pow(max(dot(n, h), 0.0), 40.0) : 0.0;
    vec3 rgb = v_tint * (ambient + 0.7 * key + 0.12 * fill) + vec3(spec);
    f_colour = vec4(min(rgb, vec3(1.0)), u_colour.a);
}
"""

FLAT_FRAGMENT = """
in vec3 v_colour;
out vec4 f_colour;
void main() {
    f_colour = vec4(v_colour, 1.0);
}
"""

FLOOR_VERTEX = """
in vec2 in_pos;  // the unit disc
out vec3 v_colour;
void main() {
    vec2 g = u_floor_centre + in_pos * u_floor_extent;
    v_colour = mix(u_background, u_floor_colour, floor_fade(g));
    gl_Position = u_view_proj * vec4(ground_point(g), 1.0);
}
"""

GRID_VERTEX = """
in vec2 in_pos;  // in cells from u_grid_origin, a grid crossing near the target
out vec3 v_colour;
void main() {
    vec2 g = u_grid_origin + in_pos * u_cell;
    v_colour = mix(u_background, u_grid_colour, floor_fade(g));
    gl_Position = u_view_proj * vec4(ground_point(g), 1.0);
}
"""

LABEL_VERTEX = """
uniform vec4 u_rect;  // x0, y0, x1, y1 in normalised device coordinates
in vec2 in_pos;       // unit square corners in [0, 1]
out vec2 v_uv;
void main() {
    v_uv = vec2(in_pos.x, 1.0 - in_pos.y);
    gl_Position = vec4(mix(u_rect.xy, u_rect.zw, in_pos), 0.0, 1.0);
}
"""

LABEL_FRAGMENT = """
uniform sampler2D u_image;
in vec2 v_uv;
out vec4 f_colour;
void main() {
    f_colour = texture(u_image, v_uv);
}
"""


def _source(*parts: str, shadow: bool = False) -> str:
    return VERSION + ("#define SHADOW\n" if shadow else "") + "".join(parts)


PROGRAMS: dict[str, tuple[str, str]] = {
    "bone": (_source(_SCENE, _FETCH, BONE_VERTEX), _source(_SCENE, LIT_FRAGMENT)),
    "joint": (_source(_SCENE, _FETCH, JOINT_VERTEX), _source(_SCENE, LIT_FRAGMENT)),
    "bone_shadow": (_source(_SCENE, _FETCH, _SHADOW_POINT, BONE_VERTEX, shadow=True), _source(FLAT_FRAGMENT)),
    "joint_shadow": (
        _source(_SCENE, _FETCH, _SHADOW_POINT, JOINT_VERTEX, shadow=True),
        _source(FLAT_FRAGMENT),
    ),
    "floor": (_source(_SCENE, FLOOR_VERTEX), _source(FLAT_FRAGMENT)),
    "grid": (_source(_SCENE, GRID_VERTEX), _source(FLAT_FRAGMENT)),
    "label": (_source(LABEL_VERTEX), _source(LABEL_FRAGMENT)),
}
"""Program name -> (vertex source, fragment source)."""
