// Per-material uniforms and textures (mirrors src/passes/shade.rs MaterialUniforms).
layout(set = 1, binding = 0) uniform MaterialUniforms {
    vec4 color;      // rgb base colour; a opacity
    vec4 specular;   // rgb specular colour; w shininess
    vec4 mapping;    // xy the texture transform's offset; z mapping: 0 uv, 1 planar, 2 cylindrical, 3 spherical, 4 box; w 1 = affine
    uvec4 flags;     // x shading: 0 phong, 1 unlit; y 1 = bump, z 1 = normal map (the BUMP, NORMAL_MAP variants); w 1 = logic op (output sRGB-encoded)
    vec4 surface;    // x bump scale (object units per unit of height); y normal map scale (x and y of the
                     // decoded normal); z the mapping rule (the MAPPING_RULE variant); w 1 = write
                     // (uv, affine u, 2), 2 = write (u, v, 0, 3) (tests only)
    vec4 reflection; // x reflectivity; y lookup: 0 none, 1 cube, 2 lat-long, 3 sphere, 4 constant colour
    vec4 alpha;      // x glTF alpha mode: 0 none (scene materials), 1 OPAQUE, 2 MASK; y MASK's alphaCutoff
    vec4 transform;  // the texture transform's linear part (a, d, b, e): mat2 columns
} material;
layout(set = 1, binding = 1) uniform texture2D base_texture;  // 1x1 white where the material has none
layout(set = 1, binding = 2) uniform sampler base_sampler;
layout(set = 1, binding = 3) uniform texture2D height_texture;  // the bump's height map (white where none)
layout(set = 1, binding = 4) uniform texture2D normal_texture;  // tangent-space normal map (white where none)
layout(set = 1, binding = 5) uniform sampler height_sampler;  // each texture's own sampler (a glTF
layout(set = 1, binding = 6) uniform sampler normal_sampler;  // file's; a scene material's filter)
