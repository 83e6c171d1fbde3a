// The sphere view's shaders: lit triangles and flat lines into an offscreen target whose
// texels egui shows as an image (gamma-encoded RGBA, premultiplied alpha, clear = transparent).

struct Uniforms {
    clip_from_world: mat4x4<f32>,
    // xyz: eye position in world space.
    eye: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = u.clip_from_world * vec4<f32>(v.pos, 1.0);
    o.world = v.pos;
    o.normal = v.normal;
    o.colour = v.colour;
    return o;
}

fn linear_from_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// Two-sided diffuse shading under a head light plus a fixed key light from above.
@fragment
fn fs_mesh(i: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let to_eye = normalize(u.eye.xyz - i.world);
    let key = normalize(vec3<f32>(0.3, -0.4, 1.0));
    let head = abs(dot(n, to_eye));
    let top = abs(dot(n, key));
    let light = 0.28 + 0.52 * head + 0.25 * top;
    let albedo = linear_from_srgb(i.colour.rgb);
    return vec4<f32>(srgb_from_linear(clamp(albedo * light, vec3<f32>(0.0), vec3<f32>(1.0))), 1.0);
}

@fragment
fn fs_line(i: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(i.colour.rgb, 1.0);
}
