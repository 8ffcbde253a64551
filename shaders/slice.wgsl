// A 2D image of one lattice slice (for the slice panels): pixel -> site, nearest.

@group(0) @binding(1) var field_tex: texture_3d<f32>;

struct Slice {
    // x: axis, y: site index along it
    axis_index: vec4<u32>,
};
@group(0) @binding(2) var<uniform> slice: Slice;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    // one triangle over the whole target; uv (0, 0) at the top left
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var o: VertexOut;
    o.clip = vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
    o.uv = vec2<f32>(xy.x, 1.0 - xy.y);
    return o;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let axis = slice.axis_index.x;
    // the two axes in the slice's plane, (axis + 1) % 3 and (axis + 2) % 3
    let u = select(axis + 1u, 0u, axis == 2u);
    let w = select(axis + 2u, axis - 1u, axis >= 1u);
    let dims = frame.grid_dims.xyz;
    var ijk = vec3<i32>(0);
    ijk[axis] = i32(slice.axis_index.y);
    ijk[u] = clamp(i32(floor(in.uv.x * f32(dims[u]))), 0, i32(dims[u]) - 1);
    ijk[w] = clamp(i32(floor((1.0 - in.uv.y) * f32(dims[w]))), 0, i32(dims[w]) - 1);
    let f = textureLoad(field_tex, ijk, 0);
    // outside (alpha 0), on the boundary without a value (0.5), or the field
    let shown = select(colormap(f.r), f.rgb, frame.display.y > 0.5);
    let c = select(select(shown, vec3<f32>(0.45), f.a < 0.75), vec3<f32>(0.08, 0.08, 0.09), f.a < 0.25);
    return finish(vec4<f32>(c, 1.0));
}
