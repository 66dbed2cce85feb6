#version 330 core
// colorbar.frag: the colour bar of a legend, the diverging map from -scale at the left edge
// to +scale at the right, opaque (drawn with overlay.vert over the legend's panel).
//
// in:        v_uv, (0, 0) at the bar's top-left
// out:       frag_color
// uniforms:  u_value_scale = 1 (the bar spans t in [-1, 1]; see colormap.glsl)
// samplers:  u_colormap, the renderer's lookup table
#include "include/colormap.glsl"

in vec2 v_uv;
out vec4 frag_color;

void main()
{
    frag_color = vec4(colormap(2.0 * v_uv.x - 1.0), 1.0);
}
