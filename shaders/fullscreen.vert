#version 450
// A triangle over the whole target at depth 0 (the far plane, reversed Z), from gl_VertexIndex.
void main() {
    vec2 p = vec2(float((gl_VertexIndex << 1) & 2), float(gl_VertexIndex & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
