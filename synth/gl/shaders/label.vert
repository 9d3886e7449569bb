#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in float part_code;
uniform mat4 P;
uniform mat4 V;
uniform mat4 M;
flat out float code;
void main()
{
    gl_Position = P * V * M * vec4(position, 1.0);
    code = part_code;
}
