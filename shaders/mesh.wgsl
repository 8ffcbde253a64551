// The skin: lit like a modelling tool's solid mode, the material map through a colormap.

@group(0) @binding(1) var map_tex: texture_2d<f32>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = frame.clip_from_world * vec4<f32>(v.position, 1.0);
    o.world = v.position;
    o.normal = v.normal;
    o.uv = v.uv;
    return o;
}

// bilinear filtering by hand (texel centres at (i + 0.5) / width, repeat), so that float
// maps need no filterable format; written without branches or integer division, which a
// software rasterizer runs for every pixel whether or not the map is shown
fn sample_map(uv: vec2<f32>) -> f32 {
    let size = vec2<f32>(textureDimensions(map_tex));
    let x = fract(uv) * size - 0.5;
    let x0 = floor(x);
    let f = x - x0;
    // x0 is in [-1, size - 1]: the left neighbour wraps to the last texel, the right to 0
    let lo = vec2<i32>(select(x0, size - 1.0, x0 < vec2<f32>(0.0)));
    let hi = vec2<i32>(select(x0 + 1.0, vec2<f32>(0.0), x0 + 1.0 >= size));
    let a = textureLoad(map_tex, lo, 0).r;
    let b = textureLoad(map_tex, vec2<i32>(hi.x, lo.y), 0).r;
    let c = textureLoad(map_tex, vec2<i32>(lo.x, hi.y), 0).r;
    let d = textureLoad(map_tex, hi, 0).r;
    return mix(mix(a, b, f.x), mix(c, d, f.x), f.y);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if (cut_away(in.world)) {
        discard;
    }
    // a value per vertex in uv.x, already in [0, 1] (the secondary motion), or the map
    let motion = frame.display.z > 1.5;
    let mapped = !motion && frame.display.z > 0.5 && in.uv.x == in.uv.x;
    let t = select(in.uv.x, sample_map(in.uv), mapped);
    var albedo = select(frame.base_color.rgb, colormap(clamp(t, 0.0, 1.0)), motion || mapped);
    var n = normalize(in.normal);
    if (!front) {
        // the inside of the skin, seen through the cut: darker, unlit by the map
        n = -n;
        albedo = vec3<f32>(0.35, 0.33, 0.32);
    }
    let l = normalize(frame.light.xyz);
    let diffuse = max(dot(n, l), 0.0);
    let v = normalize(frame.eye_world.xyz - in.world);
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), 48.0) * 0.15;
    let shade = frame.light.w + (1.0 - frame.light.w) * diffuse;
    return finish(vec4<f32>(albedo * shade + vec3<f32>(spec), 1.0));
}
