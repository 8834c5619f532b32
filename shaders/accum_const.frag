#version 450
// A constant colour (glAccum's ADD and MULT operands; the background of an accumulated sample).
layout(push_constant) uniform Const {
    vec4 value;
} c;

layout(location = 0) out vec4 out_color;

void main() {
    out_color = c.value;
}
