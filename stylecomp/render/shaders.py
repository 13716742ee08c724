"""GLSL 3.30 sources of the renderer's programs.

Bones and joints are instanced: the vertex shader reads the skeleton's points from a
``(P, 1)`` RGB32F texture by index (``texelFetch``), so a new frame uploads ``P`` points and
nothing else. The same vertex code, compiled with ``SHADOW`` defined, flattens the skeleton
onto the floor along the light for a planar shadow.
"""

VERSION = "#version 330 core\n"

_FETCH = """
uniform sampler2D u_points;
vec3 fetch_point(int i) { return texelFetch(u_points, ivec2(i, 0), 0).xyz; }
"""

# Floor colour and coverage as a function of the ground coordinates, shared by the floor
# and the shadow (which is the floor, darkened, drawn opaque so overlaps never double up).
_FLOOR_UNIFORMS = """
uniform vec3 u_background;
uniform vec3 u_floor_colour;
uniform vec3 u_grid_colour;
uniform float u_cell;
uniform vec2 u_floor_centre;
uniform float u_floor_extent;
"""

_FLOOR_SHADE = """
vec4 floor_shade(vec2 g) {
    vec2 c = g / u_cell;
    vec2 fw = max(fwidth(c), vec2(1e-6));
    // Distance to the nearest grid line in pixels, so lines stay one pixel wide and
    // anti-aliased at any distance without multisampling.
    vec2 d = abs(fract(c - 0.5) - 0.5) / fw;
    float line = 1.0 - min(min(d.x, d.y), 1.0);
    // Lines closer together than a few pixels only make moire: fade them out.
    line *= 1.0 - smoothstep(0.12, 0.4, max(fw.x, fw.y));
    vec3 rgb = mix(u_floor_colour, u_grid_colour, 0.85 * line);
    float r = length(g - u_floor_centre) / u_floor_extent;
    float alpha = 1.0 - smoothstep(0.3, 1.0, r);
    return vec4(rgb, alpha);
}
"""

_GROUND = """
uniform vec3 u_g1;
uniform vec3 u_g2;
uniform vec3 u_up;
uniform float u_floor_height;
"""

BONE_VERTEX = """
uniform mat4 u_view_proj;
uniform float u_radius;
uniform float u_taper;
uniform vec3 u_light;
in vec3 in_pos;
in vec3 in_normal;
in ivec2 in_bone;  // (child, parent) point indices
out vec3 v_world;
out vec3 v_normal;
void main() {
    vec3 a = fetch_point(in_bone.y);
    vec3 b = fetch_point(in_bone.x);
    vec3 d = b - a;
    float len = length(d);
    if (!(len > 1e-6 * u_radius)) {
        // A bone of zero length on this frame (or a NaN point): a degenerate triangle, culled.
        gl_Position = vec4(0.0);
        v_world = a;
        v_normal = u_up;
        return;
    }
    vec3 w = d / len;
    vec3 helper = abs(w.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(helper, w));
    vec3 v = cross(w, u);
    vec3 radial = u * in_pos.x + v * in_pos.y;
    float r = u_radius * mix(1.0, u_taper, in_pos.z);
    vec3 world = a + radial * r + d * in_pos.z;
    // A cone's normal leans towards its narrow end by the slope of its side.
    v_normal = normalize(radial + w * (u_radius * (1.0 - u_taper) / len));
#ifdef SHADOW
    world -= ((dot(world, u_up) - u_floor_height) / dot(u_light, u_up)) * u_light;
#endif
    v_world = world;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
"""

JOINT_VERTEX = """
uniform mat4 u_view_proj;
uniform float u_radius;
uniform vec3 u_light;
in vec3 in_pos;
in int in_index;
in float in_scale;
out vec3 v_world;
out vec3 v_normal;
void main() {
    vec3 world = fetch_point(in_index) + in_pos * (u_radius * in_scale);
#ifdef SHADOW
    world -= ((dot(world, u_up) - u_floor_height) / dot(u_light, u_up)) * u_light;
#endif
    v_world = world;
    v_normal = in_pos;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
"""

LIT_FRAGMENT = """
uniform vec4 u_colour;
uniform vec3 u_light;  // unit vector towards the light
uniform vec3 u_eye;
uniform vec3 u_up;
in vec3 v_world;
in vec3 v_normal;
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
    vec3 rgb = u_colour.rgb * (ambient + 0.7 * key + 0.12 * fill) + vec3(spec);
    f_colour = vec4(min(rgb, vec3(1.0)), u_colour.a);
}
"""

SHADOW_FRAGMENT = """
uniform float u_shadow_strength;
in vec3 v_world;
in vec3 v_normal;
out vec4 f_colour;
void main() {
    vec2 g = vec2(dot(v_world, u_g1), dot(v_world, u_g2));
    vec4 floor_rgba = floor_shade(g);
    vec3 shaded = floor_rgba.rgb * (1.0 - u_shadow_strength);
    f_colour = vec4(mix(u_background, shaded, floor_rgba.a), 1.0);
}
"""

FLOOR_VERTEX = """
uniform mat4 u_view_proj;
in vec2 in_pos;  // unit square corners in [-1, 1]
out vec2 v_ground;
void main() {
    v_ground = u_floor_centre + in_pos * u_floor_extent;
    vec3 world = u_g1 * v_ground.x + u_g2 * v_ground.y + u_up * u_floor_height;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
"""

FLOOR_FRAGMENT = """
in vec2 v_ground;
out vec4 f_colour;
void main() {
    f_colour = floor_shade(v_ground);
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
    "bone": (_source(_FETCH, _GROUND, BONE_VERTEX), _source(LIT_FRAGMENT)),
    "joint": (_source(_FETCH, _GROUND, JOINT_VERTEX), _source(LIT_FRAGMENT)),
    "bone_shadow": (
        _source(_FETCH, _GROUND, BONE_VERTEX, shadow=True),
        _source(_GROUND, _FLOOR_UNIFORMS, _FLOOR_SHADE, SHADOW_FRAGMENT),
    ),
    "joint_shadow": (
        _source(_FETCH, _GROUND, JOINT_VERTEX, shadow=True),
        _source(_GROUND, _FLOOR_UNIFORMS, _FLOOR_SHADE, SHADOW_FRAGMENT),
    ),
    "floor": (
        _source(_GROUND, _FLOOR_UNIFORMS, FLOOR_VERTEX),
        _source(_GROUND, _FLOOR_UNIFORMS, _FLOOR_SHADE, FLOOR_FRAGMENT),
    ),
    "label": (_source(LABEL_VERTEX), _source(LABEL_FRAGMENT)),
}
"""Program name -> (vertex source, fragment source)."""
