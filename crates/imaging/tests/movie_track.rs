//! A hand-built movie whose tracks are known exactly: a small and a large sphere at the wall
//! moving on straight lines, and a third sphere deeper than the wall layer that must not be
//! tracked; rendered, detected, linked and reduced to velocities.

use granseg_imaging::movie::{Focus, MovieOptions, render_frame};
use granseg_imaging::track::{Detector, LinkParams, link, wall_velocities};
use granseg_imaging::{Camera, Container, SizeClass, Sizes, Sphere};

const FPS: f64 = 1077.0;

#[test]
fn two_particles_give_their_own_tracks_and_velocities() {
    let sizes = Sizes::PAPER;
    let s = sizes.px_per_metre(24.0);
    let container = Container::PAPER;
    let camera = Camera::side(container, [0.0, 0.02], s).unwrap();
    let options = MovieOptions::default();
    let layer = 0.5 * sizes.d_large;
    let detector = Detector::calibrate(sizes, s, &options, layer).unwrap();
    let (rs, rl) = (0.5 * sizes.d_small, 0.5 * sizes.d_large);
    // small: rising at 0.2 m/s; large: falling at 0.1 m/s and drifting in x at 0.05 m/s;
    // deep: a small sphere 2 d_L behind the wall, in view but outside the layer
    let at = |k: usize| {
        let t = k as f64 / FPS;
        vec![
            Sphere { center: [0.006, rs, 0.005 + 0.2 * t], radius: rs, id: 7 },
            Sphere { center: [0.015 + 0.05 * t, rl, 0.014 - 0.1 * t], radius: rl, id: 11 },
            Sphere { center: [0.020, rs + 2.0 * sizes.d_large, 0.008], radius: rs, id: 13 },
        ]
    };
    let n = 40;
    let mut features = Vec::new();
    for k in 0..n {
        let f = render_frame(&at(k), &camera, &options, Focus::Depth(0.0), k as u64).unwrap();
        features.push(detector.detect(&f.image));
    }
    for (k, f) in features.iter().enumerate() {
        assert_eq!(f.len(), 2, "frame {k}: {f:?}");
    }
    let points = link(&features, &LinkParams { search_range_px: rs * s, memory: 2 }).unwrap();
    assert_eq!(points.iter().map(|p| p.track).max(), Some(1), "two tracks");
    for track in 0..2 {
        let pts: Vec<_> = points.iter().filter(|p| p.track == track).collect();
        assert_eq!(pts.len(), n);
        // which sphere: the first point's class
        let id = if pts[0].class == SizeClass::Large { 11 } else { 7 };
        for p in &pts {
            let sphere = at(p.frame as usize).into_iter().find(|x| x.id == id).unwrap();
            let [c, r, _] = camera.project(sphere.center);
            assert!((p.x - c).abs() < 0.35 && (p.y - r).abs() < 0.35, "{p:?} vs ({c}, {r})");
            assert_eq!(p.class, if id == 11 { SizeClass::Large } else { SizeClass::Small });
        }
    }
    let v = wall_velocities(&points, 1.0 / FPS, s);
    assert!((v.mean_m_s[0] - 0.2).abs() < 0.002, "{v:?}");
    assert!((v.mean_m_s[1] + 0.1).abs() < 0.002, "{v:?}");
    assert_eq!(v.links, [n as u64 - 1, n as u64 - 1]);
}
