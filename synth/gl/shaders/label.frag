#version 330 core
uniform int vehicle_id;
flat in float code;
out vec4 frag_color;
void main()
{
    frag_color = vec4(float(vehicle_id >> 8) / 255.0, float(vehicle_id & 255) / 255.0, code / 255.0, 1.0);
}
