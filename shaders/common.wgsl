// Shared by every pass (prepended to each pass's file). Keep in sync with gpu_data.rs.

struct Frame {
    clip_from_world: mat4x4<f32>,
    eye_world: vec4<f32>,
    // xyz: direction towards the light (world), w: ambient
    light: vec4<f32>,
    // x: axis (0, 1, 2; negative: no cut), y: plane position (world), z: side cut away (+1: above)
    cut: vec4<f32>,
    // x: colormap (0 viridis, 1 diverging), y: field shows rgb directly (1) or a scalar (0),
    // z: the skin shows the map (1), its base colour (0) or a value per vertex held in the
    // texture coordinates' u (2), w: wireframe on (1)
    display: vec4<f32>,
    // xyz: corner of site (0, 0, 0), w: cell size
    grid_origin: vec4<f32>,
    // xyz: lattice dimensions, w: unused
    grid_dims: vec4<u32>,
    base_color: vec4<f32>,
    // xyz: brush centre, w: radius (0: no cursor)
    cursor: vec4<f32>,
    cursor_normal: vec4<f32>,
    // the colormaps' tables (crates/viewer/src/colormap.rs): viridis 0..255, cool-warm
    // 256..511, display values; written once when the buffer is made (gpu_data.rs)
    colormaps: array<vec4<f32>, 512>,
};

@group(0) @binding(0) var<uniform> frame: Frame;

// t in [0, 1] read between two entries of a table, linearly (as colormap::sample does)
fn lut(base: u32, t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0) * 255.0;
    let i = min(u32(floor(x)), 255u);
    let j = min(i + 1u, 255u);
    return mix(frame.colormaps[base + i].rgb, frame.colormaps[base + j].rgb, x - f32(i));
}

// (selects rather than branches here and below: a software rasterizer runs both sides of a
// branch anyway, masked, and a select is its cheapest form)
fn colormap(t: f32) -> vec3<f32> {
    return lut(select(0u, 256u, frame.display.x > 0.5), t);
}

// whether a world point lies in the part the cross-section cuts away
fn cut_away(p: vec3<f32>) -> bool {
    let axis = i32(frame.cut.x);
    let along = select(select(p.z, p.y, axis == 1), p.x, axis == 0);
    return axis >= 0 && (along - frame.cut.y) * frame.cut.z > 0.0;
}

// true where the pipeline's target is an sRGB format, which encodes what is written: the
// colours above are display (gamma) values and must then be written linear. A pipeline
// constant, so that other targets do not pay for the conversion.
override SRGB_TARGET: bool = false;

fn linear_from_gamma(c: vec3<f32>) -> vec3<f32> {
    return select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
}

// every pass's last step
fn finish(c: vec4<f32>) -> vec4<f32> {
    if (SRGB_TARGET) {
        return vec4<f32>(linear_from_gamma(c.rgb), c.a);
    }
    return c;
}
