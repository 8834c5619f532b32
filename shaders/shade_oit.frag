#version 450
// The weighted blended OIT accumulation: shade.frag with OIT defined (two outputs).
#define OIT 1
#include "shade.frag"
