// The cross-section's cut face: the lattice field on the cut plane, one crisp cell per site.

@group(0) @binding(1) var field_tex: texture_3d<f32>;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    // a quad over the grid's extent in the cut plane
    let axis = u32(frame.cut.x);
    let lo = frame.grid_origin.xyz;
    let hi = lo + vec3<f32>(frame.grid_dims.xyz) * frame.grid_origin.w;
    let corners = array<vec2<f32>, 6>(vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(1.0, 1.0), vec2(0.0, 0.0), vec2(1.0, 1.0), vec2(0.0, 1.0));
    let c = corners[i];
    var p = vec3<f32>(0.0);
    let u = select(axis + 1u, 0u, axis == 2u);
    let w = select(axis + 2u, axis - 1u, axis >= 1u);
    p[axis] = frame.cut.y;
    p[u] = mix(lo[u], hi[u], c.x);
    p[w] = mix(lo[w], hi[w], c.y);
    var o: VertexOut;
    o.clip = frame.clip_from_world * vec4<f32>(p, 1.0);
    o.world = p;
    return o;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let h = frame.grid_origin.w;
    let ijk = vec3<i32>(floor((in.world - frame.grid_origin.xyz) / h));
    let dims = vec3<i32>(frame.grid_dims.xyz);
    if (any(ijk < vec3<i32>(0)) || any(ijk >= dims)) {
        discard;
    }
    let f = textureLoad(field_tex, ijk, 0);
    if (f.a < 0.25) {
        discard;
    }
    let shown = select(colormap(f.r), f.rgb, frame.display.y > 0.5);
    return finish(vec4<f32>(select(shown, vec3<f32>(0.45), f.a < 0.75), 1.0));
}
