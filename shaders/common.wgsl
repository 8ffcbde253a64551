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
};

@group(0) @binding(0) var<uniform> frame: Frame;

fn viridis(t: f32) -> vec3<f32> {
    // polynomial fit of matplotlib's viridis (Inigo Quilez / mattz, public domain)
    let c0 = vec3<f32>(0.2777273272234177, 0.005407344544966578, 0.3340998053353061);
    let c1 = vec3<f32>(0.1050930431085774, 1.404613529898575, 1.384590162594685);
    let c2 = vec3<f32>(-0.3308618287255563, 0.214847559468213, 0.09509516302823659);
    let c3 = vec3<f32>(-4.634230498983486, -5.799100973351585, -19.33244095627987);
    let c4 = vec3<f32>(6.228269936347081, 14.17993336680509, 56.69055260068105);
    let c5 = vec3<f32>(4.776384997670288, -13.74514537774601, -65.35303263337234);
    let c6 = vec3<f32>(-5.435455855934631, 4.645852612178535, 26.3124352495832);
    let x = clamp(t, 0.0, 1.0);
    return c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * (c5 + x * c6)))));
}

fn diverging(t: f32) -> vec3<f32> {
    // blue - white - red (Moreland's cool-warm, three control points)
    let x = clamp(t, 0.0, 1.0);
    let cold = vec3<f32>(0.230, 0.299, 0.754);
    let mid = vec3<f32>(0.865, 0.865, 0.865);
    let warm = vec3<f32>(0.706, 0.016, 0.150);
    return select(mix(mid, warm, (x - 0.5) * 2.0), mix(cold, mid, x * 2.0), x < 0.5);
}

// (selects rather than branches here and below: a software rasterizer runs both sides of a
// branch anyway, masked, and a select is its cheapest form)
fn colormap(t: f32) -> vec3<f32> {
    return select(viridis(t), diverging(t), frame.display.x > 0.5);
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
