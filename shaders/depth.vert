#version 450
// Depth pre-pass of an accumulation sample: the same position arithmetic as shade.vert, so
// the shading pass's EQUAL depth test keeps exactly the front-most fragment.
#include "common/frame.glsl"
#include "common/object.glsl"

layout(location = 0) in vec3 in_position;

void main() {
    vec4 world = object.model * vec4(in_position, 1.0);
    gl_Position = frame.view_proj * world;
}
