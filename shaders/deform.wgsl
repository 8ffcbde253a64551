// The moving skin, deformed on the GPU every frame: linear-blend skinning over a palette of
// matrices (the skinning-only pose), plus the simulation lattice's node deviations
// interpolated at each vertex by its element's trilinear weights (the secondary motion);
// then area-weighted vertex normals from the moved triangles. Vertices are 8 floats:
// position, normal, uv (gpu_data::Vertex).

struct Params {
    count: u32,
    // 0 simulated, 1 skinning only, 2 both (the ghost gets the skinning-only pose),
    // 3 the secondary motion's size through the colormap (in uv.x)
    mode: u32,
    motion_scale: f32,
    // vertices per row of workgroups (65535 workgroups a row at most)
    row: u32,
};

struct Bind {
    local: vec4<f32>,
    joints: vec4<u32>,
    joint_weights: vec4<f32>,
    nodes0: vec4<u32>,
    nodes1: vec4<u32>,
    weights0: vec4<f32>,
    weights1: vec4<f32>,
};

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> binds: array<Bind>;
@group(0) @binding(2) var<storage, read> palette: array<mat4x4<f32>>;
@group(0) @binding(3) var<storage, read> deviation: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> rest: array<f32>;
@group(0) @binding(5) var<storage, read_write> skin: array<f32>;
@group(0) @binding(6) var<storage, read_write> ghost: array<f32>;

fn vertex_index(wid: vec3<u32>, lid: u32) -> u32 {
    return wid.y * params.row + wid.x * 64u + lid;
}

@compute @workgroup_size(64)
fn positions(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let v = vertex_index(wid, lid);
    if (v >= params.count) {
        return;
    }
    let b = binds[v];
    let p = vec4<f32>(b.local.xyz, 1.0);
    let j = b.joints;
    let w = b.joint_weights;
    let kin = (w.x * (palette[j.x] * p) + w.y * (palette[j.y] * p)
        + w.z * (palette[j.z] * p) + w.w * (palette[j.w] * p)).xyz;
    let a = b.weights0;
    let c = b.weights1;
    let d = (a.x * deviation[b.nodes0.x] + a.y * deviation[b.nodes0.y]
        + a.z * deviation[b.nodes0.z] + a.w * deviation[b.nodes0.w]
        + c.x * deviation[b.nodes1.x] + c.y * deviation[b.nodes1.y]
        + c.z * deviation[b.nodes1.z] + c.w * deviation[b.nodes1.w]).xyz;
    let shown = select(kin + d, kin, params.mode == 1u);
    let o = v * 8u;
    skin[o] = shown.x;
    skin[o + 1u] = shown.y;
    skin[o + 2u] = shown.z;
    let motion = params.mode == 3u;
    skin[o + 6u] = select(rest[o + 6u], min(length(d) * params.motion_scale, 1.0), motion);
    skin[o + 7u] = select(rest[o + 7u], 0.0, motion);
    ghost[o] = kin.x;
    ghost[o + 1u] = kin.y;
    ghost[o + 2u] = kin.z;
    ghost[o + 3u] = rest[o + 3u];
    ghost[o + 4u] = rest[o + 4u];
    ghost[o + 5u] = rest[o + 5u];
    ghost[o + 6u] = rest[o + 6u];
    ghost[o + 7u] = rest[o + 7u];
}
