#version 450
// One triangle over the whole viewport. v_uv is (0, 0) at the top-left and (1, 1) at the
// bottom-right under a plain viewport (the environment passes set one); under the shading
// passes' y-flipped viewport it runs bottom-up (passes that read texels use gl_FragCoord).
layout(location = 0) out vec2 v_uv;

void main() {
    vec2 p = vec2(float((gl_VertexIndex << 1) & 2), float(gl_VertexIndex & 2));
    v_uv = p;
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
