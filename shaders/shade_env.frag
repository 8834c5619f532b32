#version 450
// The shading pass with environment reflections: shade.frag with ENVMAP defined
// (build.rs drops the included file's #version line).
#define ENVMAP 1
#include "shade.frag"
