#version 450
// The weighted blended OIT accumulation with environment reflections.
#define ENVMAP 1
#define OIT 1
#include "shade.frag"
