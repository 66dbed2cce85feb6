#version 330 core
// imgui.vert: the panel's triangles as Dear ImGui lists them, in framebuffer pixels.
//
// in:        in_position (vec2, pixels from the top-left), in_uv (vec2, into the texture
//            of the draw command), in_color (vec4, normalised from RGBA8)
// out:       v_uv, v_color
// uniforms:  u_viewport = the framebuffer's (width, height) in pixels
uniform vec2 u_viewport;

in vec2 in_position;
in vec2 in_uv;
in vec4 in_color;

out vec2 v_uv;
out vec4 v_color;

void main()
{
    v_uv = in_uv;
    v_color = in_color;
    gl_Position = vec4(2.0 * in_position.x / u_viewport.x - 1.0,
                       1.0 - 2.0 * in_position.y / u_viewport.y, 0.0, 1.0);
}
