#version 450
// fullscreen.vert without its varying, for fragment shaders that read gl_FragCoord only: an
// unconsumed output is a validation-layer performance warning (OutputNotConsumed).
void main() {
    vec2 p = vec2(float((gl_VertexIndex << 1) & 2), float(gl_VertexIndex & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
