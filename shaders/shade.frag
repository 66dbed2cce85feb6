#version 330 core
// shade.frag: two-sided Blinn-Phong under a headlight, in one colour or by a scalar.
//
// in:        v_eye_position, v_eye_normal, v_value (COLOR_BY_VALUE)
// out:       frag_color, opaque
// uniforms:  u_color (the surface colour when not colouring by value)
//            u_value_scale, u_colormap (COLOR_BY_VALUE; see colormap.glsl)
#define COLOR_BY_VALUE 0
#include "include/lighting.glsl"

uniform vec3 u_color;

in vec3 v_eye_position;
in vec3 v_eye_normal;
out vec4 frag_color;
#if COLOR_BY_VALUE
#include "include/colormap.glsl"
in float v_value;
#endif

void main()
{
#if COLOR_BY_VALUE
    vec3 albedo = colormap(v_value);
#else
    vec3 albedo = u_color;
#endif
    frag_color = vec4(headlight(albedo, v_eye_position, v_eye_normal), 1.0);
}
