// Per-frame uniforms shared by every shading pipeline (std140; mirrors src/passes/shade.rs FrameUniforms).
struct Light {
    vec4 position;  // w = 0: xyz is the direction the light travels; w = 1: xyz is its position
    vec4 color;     // rgb = colour * intensity
};

layout(set = 0, binding = 0) uniform FrameUniforms {
    mat4 view_proj;
    mat4 view;
    vec4 camera_pos;   // xyz
    vec4 ambient;      // rgb
    vec4 fog_color;    // rgb; w = mode: 0 none, 1 linear, 2 exp, 3 exp2
    vec4 fog_params;   // x density, y start, z end, w distance: 0 radial, 1 eye-space depth
    uvec4 counts;      // x = number of lights; y = 1 in a mirrored view (a cube face of a mirror pre-pass);
                       // z = 1 when the target is 32-bit float (else the shading pass clamps to 65504);
                       // w = output.sample_clamp as float bits (0: off)
    vec4 background;   // an accumulation sample's background (the MINUS_BACKGROUND variant)
    Light lights[8];
} frame;
