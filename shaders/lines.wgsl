// Lines over the skin: the wireframe overlay (edges of the mesh) and the brush cursor (a
// ring on the surface's tangent plane at the brush centre).

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_wire(@location(0) position: vec3<f32>) -> VertexOut {
    var o: VertexOut;
    o.clip = frame.clip_from_world * vec4<f32>(position, 1.0);
    // drawn slightly towards the eye so the lines win against their own triangles
    o.clip.z = o.clip.z - 2e-4 * o.clip.w;
    o.world = position;
    o.color = vec4<f32>(0.05, 0.05, 0.06, 0.55);
    return o;
}

@vertex
fn vs_cursor(@builtin(vertex_index) i: u32) -> VertexOut {
    let n = normalize(frame.cursor_normal.xyz);
    var t = cross(n, vec3<f32>(0.0, 1.0, 0.0));
    if (length(t) < 1e-3) {
        t = cross(n, vec3<f32>(1.0, 0.0, 0.0));
    }
    t = normalize(t);
    let b = cross(n, t);
    let a = f32(i) / 64.0 * 6.2831853;
    let r = frame.cursor.w;
    let p = frame.cursor.xyz + r * (cos(a) * t + sin(a) * b) + n * (0.02 * r);
    var o: VertexOut;
    o.clip = frame.clip_from_world * vec4<f32>(p, 1.0);
    o.world = p;
    o.color = vec4<f32>(1.0, 0.85, 0.25, 1.0);
    return o;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    if (in.color.a < 0.9 && cut_away(in.world)) {
        discard;
    }
    return finish(in.color);
}
