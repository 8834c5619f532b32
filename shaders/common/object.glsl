// Per-draw push constants (mirrors src/passes/shade.rs ObjectPush): 128 bytes, the guaranteed minimum.
layout(push_constant) uniform ObjectPush {
    mat4 model;
    mat4 normal_matrix;  // upper 3x3 is the inverse transpose of the model matrix
} object;
