//! Rendering tests on the headless adapter (lavapipe in CI; never skipped there).

use marrow_lattice::shapes::{cuboid, uv_sphere};
use marrow_lattice::{Channel, Dirty, Lattice, MapImage, MapSource, Scale, Settings};
use marrow_viewer::{
    render_to_pixels, Camera, Cut, Field, Gpu, Picker, SceneRenderer, SliceRenderer, View,
    ViewPreset, OFFSCREEN_FORMAT,
};

fn gpu() -> Gpu {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let d = std::env::temp_dir().join("marrow-xdg");
        let _ = std::fs::create_dir_all(&d);
        std::env::set_var("XDG_RUNTIME_DIR", d);
    }
    Gpu::headless().expect("a Vulkan adapter (lavapipe: apt-get install mesa-vulkan-drivers)")
}

fn lattice(mesh: marrow_lattice::Mesh, n: u32) -> Lattice {
    Lattice::bake(
        mesh,
        Settings {
            resolution: n,
            ..Default::default()
        },
    )
    .unwrap()
}

/// The viridis polynomial of common.wgsl, on the CPU, to 8 bits.
fn viridis(t: f32) -> [u8; 3] {
    marrow_viewer::viridis_u8(t)
}

#[test]
fn sphere_slice_shows_the_distance_rings_exactly() {
    let gpu = gpu();
    let lat = lattice(uv_sphere([0.0; 3], 1.0, 48, 24), 24);
    let scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, None, Field::Distance);
    let mut slices = SliceRenderer::new(&gpu, OFFSCREEN_FORMAT);
    let g = &lat.geometry;
    let k = g.grid.dims[2] / 2;
    let mut view = View::new(
        Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::Front),
        [64, 64],
    );
    // both colormaps: the CPU ones the app's map view uses match the shaders'
    for diverging in [false, true] {
        view.diverging = diverging;
        let (px, size) = slices.render_to_pixels(&gpu, &scene, &view, 2, k, 1);
        // across z, the image's x runs along x and its y upwards along y: one pixel per site
        assert_eq!(size, [g.grid.dims[0] as u32, g.grid.dims[1] as u32]);
        let top = g.largest_distance().max(2) as f32;
        let mut rings = std::collections::BTreeSet::new();
        for y in 0..size[1] as usize {
            for x in 0..size[0] as usize {
                let j = size[1] as usize - 1 - y;
                let p = &px[(y * size[0] as usize + x) * 4..][..3];
                match g.rank_at(g.grid.linear([x, j, k])) {
                    Some(r) => {
                        let d = g.distance(r);
                        rings.insert(d);
                        let want =
                            marrow_viewer::colormap_u8((d as f32 - 1.0) / (top - 1.0), diverging);
                        // the GPU evaluates the same polynomial in f32 and rounds to 8 bits: one
                        // level of difference allowed for rounding at .5
                        for c in 0..3 {
                            assert!(
                                (p[c] as i32 - want[c] as i32).abs() <= 1,
                                "site ({x}, {j}): {p:?} vs {want:?}"
                            );
                        }
                    }
                    None => assert_eq!(p, [20, 20, 23], "outside at ({x}, {j})"),
                }
            }
        }
        // a ball 12 sites in radius has a ring for every depth
        assert!(rings.len() >= 11, "{rings:?}");
    }
}

/// A shape with a known map, rendered and compared with a stored image.
#[test]
fn textured_box_matches_its_reference_image() {
    let gpu = gpu();
    let mut lat = lattice(cuboid([0.0; 3], [1.0, 0.6, 0.4]), 16);
    // left half of the texture 0.1, right half 0.9
    let w = 32;
    let texels = (0..w * w)
        .map(|i| if i % w < w / 2 { 0.1 } else { 0.9 })
        .collect();
    let ch = lat
        .add_channel(
            Channel::new("s", "", 0.0, 0.0, 1.0, Scale::Linear).unwrap(),
            MapSource::Image(MapImage::new(w, w, texels).unwrap()),
        )
        .unwrap();
    let scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, Some(ch), Field::Value(ch));
    let mut view = View::new(
        Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::ThreeQuarter),
        [96, 72],
    );
    view.cut = Some(Cut {
        axis: 2,
        position: 0.2,
        above: true,
    });
    let px = render_to_pixels(&gpu, &scene, &view);
    compare_with_reference("textured_box", &px, view.size);
}

/// Compares with `tests/reference/NAME.png` (written where missing or with UPDATE_SNAPSHOTS=1).
fn compare_with_reference(name: &str, px: &[u8], size: [u32; 2]) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("tests/reference/{name}.png"));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() || !path.exists() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        image::RgbaImage::from_raw(size[0], size[1], px.to_vec())
            .unwrap()
            .save(&path)
            .unwrap();
        if std::env::var_os("CI").is_some() {
            panic!("{} was missing in CI; commit it", path.display());
        }
        return;
    }
    let reference = image::open(&path).unwrap().to_rgba8();
    assert_eq!(reference.dimensions(), (size[0], size[1]));
    // lavapipe renders deterministically; other drivers may rasterize edges differently:
    // allow 1% of pixels to differ by more than 8 levels (edges), and none by more than
    // that elsewhere
    let mut bad = 0;
    for (a, b) in reference.as_raw().chunks(4).zip(px.chunks(4)) {
        if (0..3).any(|c| (a[c] as i32 - b[c] as i32).abs() > 8) {
            bad += 1;
        }
    }
    let limit = (size[0] * size[1]) as usize / 100;
    if bad > limit {
        let out = path.with_extension("actual.png");
        image::RgbaImage::from_raw(size[0], size[1], px.to_vec())
            .unwrap()
            .save(&out)
            .unwrap();
        panic!(
            "{bad} pixels differ from {} (limit {limit}); see {}",
            path.display(),
            out.display()
        );
    }
}

#[test]
fn picking_returns_the_triangle_and_texture_coordinate_under_a_pixel() {
    let lat = lattice(cuboid([0.0; 3], [1.0, 1.0, 1.0]), 8);
    let skin = &lat.geometry.skin;
    let picker = Picker::new(skin);
    let camera = Camera::framing(skin.lo, skin.hi, ViewPreset::Front);
    let size = [200, 100];
    // the centre pixel sees the middle of the +z face, whose texture spans the whole map
    let p = picker
        .pick(skin, &camera, [100.0, 50.0], size, None)
        .unwrap();
    assert_eq!(skin.face_normals[p.triangle as usize], [0.0, 0.0, 1.0]);
    assert!((p.world[2] - 1.0).abs() < 1e-9);
    assert!(
        (p.uv[0] - 0.5).abs() < 1e-3 && (p.uv[1] - 0.5).abs() < 1e-3,
        "{:?}",
        p.uv
    );
    assert!((p.normal[2] - 1.0).abs() < 0.5);
    // the +z face's two triangles are 10 and 11 in the box's triangle order; the upper right
    // of the face is triangle 10 (corners (0,0), (1,0), (1,1))
    let q = picker
        .pick(skin, &camera, [120.0, 40.0], size, None)
        .unwrap();
    assert_eq!(q.triangle, 10);
    assert!(q.uv[0] > 0.5 && q.uv[1] > 0.5);
    // off the box: nothing
    assert!(picker.pick(skin, &camera, [2.0, 2.0], size, None).is_none());
    // with the front half cut away, the ray reaches the back face
    let cut = Cut {
        axis: 2,
        position: 0.5,
        above: true,
    };
    let b = picker
        .pick(skin, &camera, [100.0, 50.0], size, Some(cut))
        .unwrap();
    assert!(b.world[2].abs() < 1e-9);
}

/// Paints the map texels `rect` of channel `ch` to 0.95, updates the lattice incrementally
/// and uploads only what changed (the map rectangle, the field's box) to `scene`.
fn dab_and_upload(
    gpu: &Gpu,
    lat: &mut Lattice,
    ch: usize,
    scene: &mut SceneRenderer,
    rect: [u32; 4],
) {
    if let MapSource::Image(img) = lat.source_mut(ch).unwrap() {
        for y in rect[1]..rect[3] {
            for x in rect[0]..rect[2] {
                img.texels[(x + img.width * y) as usize] = 0.95;
            }
        }
    }
    let report = lat
        .update(
            ch,
            &Dirty::Rect {
                x0: rect[0],
                y0: rect[1],
                x1: rect[2],
                y1: rect[3],
            },
        )
        .unwrap();
    let (lo, hi) = report.bounds(&lat.geometry).expect("the dab changed sites");
    let MapSource::Image(img) = lat.source(ch).unwrap() else {
        unreachable!()
    };
    scene.update_map_rect(gpu, img, rect);
    scene.update_field_box(gpu, lat, lo, hi);
}

#[test]
fn partial_updates_give_the_image_of_a_full_upload() {
    let gpu = gpu();
    let mut lat = lattice(marrow_lattice::shapes::humanoid(), 48);
    let w = 128;
    let ch = lat
        .add_channel(
            Channel::new("E", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::Image(MapImage::filled(w, w, 0.3)),
        )
        .unwrap();
    let mut scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, Some(ch), Field::Value(ch));
    let full_bytes = scene.uploaded_bytes;
    let mut view = View::new(
        Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::Front),
        [120, 120],
    );
    view.cut = Some(Cut {
        axis: 2,
        position: 0.0,
        above: true,
    });
    let before = render_to_pixels(&gpu, &scene, &view);
    // a dab on the chest's texture (part 1 of the atlas: column 1, row 0)
    let uploaded = scene.uploaded_bytes;
    dab_and_upload(&gpu, &mut lat, ch, &mut scene, [40, 10, 56, 40]);
    let partial = scene.uploaded_bytes - uploaded;
    assert!(
        partial * 4 < full_bytes,
        "partial {partial} of {full_bytes} bytes"
    );
    let after = render_to_pixels(&gpu, &scene, &view);
    assert_ne!(before, after, "the dab shows");
    let fresh = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, Some(ch), Field::Value(ch));
    assert_eq!(
        after,
        render_to_pixels(&gpu, &fresh, &view),
        "partial and full uploads differ"
    );
}

#[test]
fn every_field_renders() {
    let gpu = gpu();
    let mut lat = lattice(uv_sphere([0.0; 3], 1.0, 24, 12), 16);
    lat.add_channel(
        Channel::new("v", "", 0.0, 0.0, 1.0, Scale::Linear).unwrap(),
        MapSource::Image(MapImage::filled(4, 4, 0.5)),
    )
    .unwrap();
    for field in [
        Field::Value(0),
        Field::Propagated(0),
        Field::Distance,
        Field::Normal,
        Field::Influence,
        Field::Boundary,
    ] {
        let scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, Some(0), field);
        let mut view = View::new(
            Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::Front),
            [48, 48],
        );
        view.cut = Some(Cut {
            axis: 2,
            position: 0.0,
            above: true,
        });
        view.wireframe = true;
        view.cursor = Some(marrow_viewer::Cursor {
            centre: [0.0, 0.0, 1.0],
            normal: [0.0, 0.0, 1.0],
            radius: 0.3,
        });
        let px = render_to_pixels(&gpu, &scene, &view);
        // the centre shows the cut face, not the background
        let c = &px[(24 * 48 + 24) * 4..][..3];
        assert_ne!(c, [43, 43, 46], "{field:?}");
    }
}

#[test]
fn sphere_cut_face_in_the_3d_view_shows_the_deepest_site_at_the_centre() {
    let gpu = gpu();
    let lat = lattice(uv_sphere([0.0; 3], 1.0, 48, 24), 24);
    let scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, None, Field::Distance);
    let mut view = View::new(
        Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::Front),
        [101, 101],
    );
    view.cut = Some(Cut {
        axis: 2,
        position: 0.0,
        above: true,
    });
    let px = render_to_pixels(&gpu, &scene, &view);
    let at = |x: usize, y: usize| {
        [
            px[(y * 101 + x) * 4],
            px[(y * 101 + x) * 4 + 1],
            px[(y * 101 + x) * 4 + 2],
        ]
    };
    // the centre pixel looks at the cut face's centre, the deepest sites (t = 1), within one
    // level of rounding
    let want = viridis(1.0);
    let c = at(50, 50);
    assert!(
        (0..3).all(|k| (c[k] as i32 - want[k] as i32).abs() <= 1),
        "{c:?} vs {want:?}"
    );
    // walking out along the middle row the depth falls ring by ring: the colour's green
    // (which rises with t in viridis) never increases until the rim
    let greens: Vec<u8> = (50..75).map(|x| at(x, 50)[1]).collect();
    assert!(greens.windows(2).all(|w| w[1] <= w[0]), "{greens:?}");
    assert!(greens[0] > greens[24]);
}

#[test]
fn a_moved_skin_is_drawn_and_picked_where_it_moved_and_back_at_rest() {
    let gpu = gpu();
    let lat = lattice(cuboid([0.0; 3], [1.0, 1.0, 1.0]), 8);
    let mut scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, None, Field::Distance);
    // a wide view, so the box can move sideways inside it
    let skin = &lat.geometry.skin;
    let camera = Camera::framing([-2.0, -0.5, 0.0], [3.0, 1.5, 1.0], ViewPreset::Front);
    let mut view = View::new(camera, [200, 100]);
    view.show_map = false;
    let lit = |px: &[u8]| -> Vec<usize> {
        // columns where the skin covers the middle row (the background is dark grey)
        (0..200usize)
            .filter(|&x| {
                let p = &px[(50 * 200 + x) * 4..][..3];
                p.iter().map(|&c| c as u32).sum::<u32>() > 3 * 110
            })
            .collect()
    };
    let at_rest = lit(&render_to_pixels(&gpu, &scene, &view));
    assert!(!at_rest.is_empty());
    // moved one unit along +x
    let moved: Vec<[f32; 3]> = skin
        .mesh
        .positions
        .iter()
        .map(|p| [p[0] as f32 + 1.0, p[1] as f32, p[2] as f32])
        .collect();
    scene.set_pose(&gpu, Some(&moved), None, None);
    let shifted = lit(&render_to_pixels(&gpu, &scene, &view));
    // the front face's centre moves where the camera projects it, within two pixels (the
    // sides seen in perspective shift the lit span's middle a little)
    let project = |x: f32| {
        let c = camera.clip_from_world(2.0) * glam::Vec4::new(x, 0.5, 1.0, 1.0);
        (c.x / c.w + 1.0) as f64 * 100.0
    };
    let mid = |c: &[usize]| (c[0] + c[c.len() - 1]) as f64 / 2.0;
    let expected = project(1.5) - project(0.5);
    assert!(expected > 10.0);
    assert!(
        (mid(&shifted) - mid(&at_rest) - expected).abs() <= 2.0,
        "{} -> {}, expected a shift of {expected}",
        mid(&at_rest),
        mid(&shifted)
    );
    assert!(shifted.len().abs_diff(at_rest.len()) <= 2);
    // picking follows the moved skin and answers on the rest skin
    let picker = Picker::new(skin);
    let px = [mid(&shifted) as f32, 50.0];
    assert!(picker.pick(skin, &camera, px, [200, 100], None).is_none());
    let p = picker
        .pick_moved(skin, &moved, &camera, px, [200, 100], None)
        .unwrap();
    assert!(
        (p.world[2] - 1.0).abs() < 1e-6,
        "the +z face at rest: {:?}",
        p.world
    );
    assert!((p.world[0] - 0.5).abs() < 0.05, "{:?}", p.world);
    // values on the skin through the colormap: 1 everywhere is viridis' yellow
    let ones = vec![1.0f32; moved.len()];
    scene.set_pose(&gpu, Some(&moved), None, Some(&ones));
    view.skin_values = true;
    let px = render_to_pixels(&gpu, &scene, &view);
    let c = mid(&shifted) as usize;
    let p = &px[(50 * 200 + c) * 4..][..3];
    let y = viridis(1.0);
    // lit from the headlight: the shade scales the colour, so compare its hue
    assert!(
        p[0] > p[2] && p[1] > p[2] && y[0] > y[2],
        "{p:?} against viridis {y:?}"
    );
    // back at rest
    view.skin_values = false;
    scene.set_pose(&gpu, None, None, None);
    assert_eq!(lit(&render_to_pixels(&gpu, &scene, &view)), at_rest);
}

/// A lattice and a map larger than the GPU's textures (issue 12: `marrow render` and the app
/// panicked on them) are drawn at every k-th site and texel: here a stand-in GPU whose 3D
/// textures stop at 16 texels a side and 2D ones at 64. The slice shows exactly the sites
/// it keeps, the 3D view and its cut face render, and a dab's partial upload gives the
/// image of a fresh upload.
#[test]
fn a_lattice_and_a_map_larger_than_the_gpu_allows_are_drawn_coarser() {
    let _ = gpu();
    let small = Gpu::headless_with_limits(|l| {
        l.max_texture_dimension_3d = 16;
        l.max_texture_dimension_2d = 64;
    })
    .unwrap();
    let mut lat = lattice(uv_sphere([0.0; 3], 1.0, 48, 24), 40);
    let (mw, mh) = (150u32, 100u32);
    let ch = lat
        .add_channel(
            Channel::new("E", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::Image(MapImage::filled(mw, mh, 0.3)),
        )
        .unwrap();
    let g = &lat.geometry;
    let dims = g.grid.dims;
    let mut scene = SceneRenderer::new(&small, OFFSCREEN_FORMAT, &lat, Some(ch), Field::Distance);
    let (step, map_step) = scene.display_steps();
    // the largest axis (about 42 sites) needs a stride of 3 to fit in 16; the map's 150
    // texels need 3 to fit in 64
    assert_eq!(step, dims.iter().max().unwrap().div_ceil(16));
    assert_eq!(step, 3);
    assert_eq!(map_step, 3);
    assert_eq!(scene.grid_dims(), dims.map(|n| n.div_ceil(3)));
    let note = scene.display_note(&small).expect("a note");
    assert!(
        note.contains("every 3rd site") && note.contains("every 3rd texel"),
        "{note}"
    );
    // the full-size GPU draws everything
    let full = SceneRenderer::new(&gpu(), OFFSCREEN_FORMAT, &lat, Some(ch), Field::Distance);
    assert_eq!(full.display_steps(), (1, 1));
    assert_eq!(full.display_note(&gpu()), None);

    // the slice across z through site k shows the drawn sites (i 3, j 3, 3 (k / 3))
    let mut slices = SliceRenderer::new(&small, OFFSCREEN_FORMAT);
    let k = dims[2] / 2;
    let view = View::new(
        Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::Front),
        [64, 64],
    );
    let (px, size) = slices.render_to_pixels(&small, &scene, &view, 2, k, 1);
    let shown = scene.grid_dims();
    assert_eq!(size, [shown[0] as u32, shown[1] as u32]);
    let top = g.largest_distance().max(2) as f32;
    let mut inside = 0;
    for y in 0..size[1] as usize {
        for x in 0..size[0] as usize {
            let j = size[1] as usize - 1 - y;
            let site = [x * 3, j * 3, k / 3 * 3];
            let p = &px[(y * size[0] as usize + x) * 4..][..3];
            match g.rank_at(g.grid.linear(site)) {
                Some(r) => {
                    inside += 1;
                    let want = marrow_viewer::colormap_u8(
                        (g.distance(r) as f32 - 1.0) / (top - 1.0),
                        false,
                    );
                    for c in 0..3 {
                        assert!((p[c] as i32 - want[c] as i32).abs() <= 1, "{site:?}: {p:?}");
                    }
                }
                None => assert_eq!(p, [20, 20, 23], "outside at {site:?}"),
            }
        }
    }
    assert!(inside > 50, "{inside} sites inside");

    // the 3D view with a cut, before and after a dab on the map
    // (at most 64 pixels: the stand-in GPU's render targets stop there too)
    let mut v3 = View::new(
        Camera::framing(scene.bounds.0, scene.bounds.1, ViewPreset::Front),
        [64, 64],
    );
    v3.cut = Some(Cut {
        axis: 2,
        position: 0.0,
        above: true,
    });
    scene.set_field(&small, &lat, Field::Value(ch));
    let before = render_to_pixels(&small, &scene, &v3);
    dab_and_upload(&small, &mut lat, ch, &mut scene, [10, 10, 140, 90]);
    let after = render_to_pixels(&small, &scene, &v3);
    assert_ne!(before, after, "the dab shows");
    let fresh = SceneRenderer::new(&small, OFFSCREEN_FORMAT, &lat, Some(ch), Field::Value(ch));
    assert_eq!(
        after,
        render_to_pixels(&small, &fresh, &v3),
        "partial and full uploads differ"
    );
}

/// The GPU deformer moves the skin as the CPU would: linear-blend skinning over the palette
/// plus the nodes' deviations by each vertex's weights, then area-weighted normals of the
/// moved triangles (`moved_vertices`), within f32 rounding; the skinning-only mode drops
/// the deviations and the motion mode carries their size in u.
#[test]
fn the_skin_is_deformed_on_the_gpu_as_on_the_cpu() {
    use marrow_viewer::{moved_vertices, Deformation, Shown, SkinBinding, Vertex};
    let gpu = gpu();
    let lat = lattice(uv_sphere([0.0; 3], 1.0, 24, 12), 8);
    let mut scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, None, Field::Distance);
    let rest: Vec<Vertex> = scene.read_skin(&gpu);
    let mesh = &lat.geometry.skin.mesh;
    let n = mesh.positions.len();
    let indices: Vec<u32> = lat
        .geometry
        .skin
        .kept
        .iter()
        .flat_map(|&t| mesh.triangles[t as usize])
        .collect();
    // two joints: a shift, and a turn about z with a lift; each vertex blends them by x
    let shift = glam::Mat4::from_translation(glam::Vec3::new(0.25, 0.0, 0.0));
    let turn = glam::Mat4::from_translation(glam::Vec3::new(0.0, 0.5, 0.0))
        * glam::Mat4::from_rotation_z(0.6);
    let palette = [shift.to_cols_array(), turn.to_cols_array()];
    let nodes = 27;
    let deviation: Vec<[f32; 3]> = (0..nodes)
        .map(|i| {
            let f = i as f32;
            [
                0.01 * (f * 0.7).sin(),
                0.02 * (f * 1.3).cos(),
                -0.015 * (f * 0.4).sin(),
            ]
        })
        .collect();
    let binding = SkinBinding {
        local: mesh
            .positions
            .iter()
            .map(|p| [p[0] as f32 - 0.1, p[1] as f32, p[2] as f32])
            .collect(),
        influences: mesh
            .positions
            .iter()
            .map(|p| {
                let w = (0.5 + 0.5 * p[0] as f32).clamp(0.0, 1.0);
                [(0, 1.0 - w), (1, w), (0, 0.0), (1, 0.0)]
            })
            .collect(),
        embedding: (0..n)
            .map(|v| {
                let base = (v * 5) as u32;
                let nodes = std::array::from_fn(|k| (base + k as u32 * 3) % nodes as u32);
                let weights = std::array::from_fn(|k| (k + 1) as f32 / 36.0);
                (nodes, weights)
            })
            .collect(),
        node_count: nodes,
        palette_len: 2,
    };
    scene.bind_skin(&gpu, 7, &binding);
    assert_eq!(scene.bound(), Some(7));
    let (kin, dev): (Vec<glam::Vec3>, Vec<glam::Vec3>) = (0..n)
        .map(|v| {
            let l = glam::Vec3::from_array(binding.local[v]);
            let k: glam::Vec3 = binding.influences[v]
                .iter()
                .map(|&(j, w)| {
                    w * glam::Mat4::from_cols_array(&palette[j as usize]).transform_point3(l)
                })
                .sum();
            let (nd, w) = &binding.embedding[v];
            let d: glam::Vec3 = (0..8)
                .map(|c| w[c] * glam::Vec3::from_array(deviation[nd[c] as usize]))
                .sum();
            (k, d)
        })
        .unzip();
    let close = |a: [f32; 3], b: [f32; 3], tol: f32| (0..3).all(|i| (a[i] - b[i]).abs() <= tol);
    for shown in [Shown::Simulated, Shown::Skinned, Shown::Motion(20.0)] {
        let frame = Deformation {
            palette: &palette,
            deviation: &deviation,
            shown,
        };
        assert!(scene.deform(&gpu, &frame));
        let got = scene.read_skin(&gpu);
        let positions: Vec<[f32; 3]> = (0..n)
            .map(|v| {
                let p = if shown == Shown::Skinned {
                    kin[v]
                } else {
                    kin[v] + dev[v]
                };
                p.to_array()
            })
            .collect();
        let want = moved_vertices(&rest, &indices, &positions);
        for v in 0..n {
            assert!(
                close(got[v].position, want[v].position, 1e-5),
                "{shown:?} vertex {v}: {:?} against {:?}",
                got[v].position,
                want[v].position
            );
            assert!(
                close(got[v].normal, want[v].normal, 1e-4),
                "{shown:?} normal {v}: {:?} against {:?}",
                got[v].normal,
                want[v].normal
            );
            let uv = match shown {
                Shown::Motion(s) => [(dev[v].length() * s).min(1.0), 0.0],
                _ => rest[v].uv,
            };
            assert!(
                (got[v].uv[0] - uv[0]).abs() <= 1e-5 || (uv[0].is_nan() && got[v].uv[0].is_nan()),
                "{shown:?} uv {v}"
            );
        }
        // the skin did move: the check compares something
        assert!((0..n).any(|v| !close(got[v].position, rest[v].position, 0.05)));
    }
    // back to rest
    scene.set_pose(&gpu, None, None, None);
    let back = scene.read_skin(&gpu);
    assert!((0..n).all(|v| back[v].position == rest[v].position));
}
