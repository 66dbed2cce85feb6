#version 330 core
// imgui.frag: a panel triangle, its vertex colour times its texture (the font atlas, or
// any texture the panel shows).
//
// in:        v_uv, v_color
// out:       frag_color, straight alpha
// samplers:  u_texture, RGBA8
uniform sampler2D u_texture;

in vec2 v_uv;
in vec4 v_color;
out vec4 frag_color;

void main()
{
    frag_color = v_color * texture(u_texture, v_uv);
}
