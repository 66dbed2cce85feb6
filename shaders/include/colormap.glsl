// colormap.glsl: a scalar (a cage vertex's weight) to a colour of the diverging map.
//
// colormap(v) -> rgb
//   v on the symmetric scale [-u_value_scale, u_value_scale]: a neutral grey at 0, orange
//   growing with v > 0, the opposite blue with v < 0 (viewer/colormap.py builds the table)
// uniforms: u_value_scale = the largest |v| shown, > 0
// samplers: u_colormap, RGBA8 (odd size) x 1, linear filtering; its middle texel is v = 0

uniform sampler2D u_colormap;
uniform float u_value_scale;

vec3 colormap(float v)
{
    float t = clamp(0.5 + 0.5 * v / u_value_scale, 0.0, 1.0);
    float size = float(textureSize(u_colormap, 0).x);
    // sample texel centres so -scale, 0 and +scale hit the first, middle and last entries
    float x = (t * (size - 1.0) + 0.5) / size;
    return texture(u_colormap, vec2(x, 0.5)).rgb;
}
