// The moving skin's normals, after deform.wgsl moved its positions: each vertex sums the
// (twice-area, so area-weighted) normals of the triangles around it, as the rest normals
// are made; a vertex of no triangle (or of collapsed ones only) keeps its rest normal.

struct Params {
    count: u32,
    mode: u32,
    motion_scale: f32,
    row: u32,
};

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> around_start: array<u32>;
@group(0) @binding(2) var<storage, read> around: array<u32>;
@group(0) @binding(3) var<storage, read> triangles: array<u32>;
@group(0) @binding(4) var<storage, read> rest: array<f32>;
@group(0) @binding(5) var<storage, read_write> skin: array<f32>;

fn vertex_index(wid: vec3<u32>, lid: u32) -> u32 {
    return wid.y * params.row + wid.x * 64u + lid;
}

fn moved(i: u32) -> vec3<f32> {
    return vec3<f32>(skin[i * 8u], skin[i * 8u + 1u], skin[i * 8u + 2u]);
}

@compute @workgroup_size(64)
fn normals(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let v = vertex_index(wid, lid);
    if (v >= params.count) {
        return;
    }
    var n = vec3<f32>(0.0);
    for (var k = around_start[v]; k < around_start[v + 1u]; k = k + 1u) {
        let t = around[k] * 3u;
        let a = moved(triangles[t]);
        n = n + cross(moved(triangles[t + 1u]) - a, moved(triangles[t + 2u]) - a);
    }
    let o = v * 8u;
    let keep = dot(n, n) > 0.0;
    let u = n * inverseSqrt(select(1.0, dot(n, n), keep));
    skin[o + 3u] = select(rest[o + 3u], u.x, keep);
    skin[o + 4u] = select(rest[o + 4u], u.y, keep);
    skin[o + 5u] = select(rest[o + 5u], u.z, keep);
}
