#version 450
// fullscreen.vert without v_uv, for fragment shaders that do not read it (an unconsumed
// output is a validation warning).
void main() {
    vec2 p = vec2(float((gl_VertexIndex << 1) & 2), float(gl_VertexIndex & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
