//! `granseg movie` and `granseg track` end to end: a short real run filmed and tracked with
//! `--validate`, and the bad inputs (a file of the wrong layout, a frame rate too low to link,
//! an empty wall layer) refused with exit code 2 and a message naming the value.

mod common;

use std::path::Path;

use granseg_h5::{H5Reader, H5Writer};

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch_in("movie", name)
}

use common::SHORT_MOVIE_CONFIG as CONFIG;

#[test]
fn a_short_run_is_filmed_tracked_and_validated() {
    let dir = scratch("real");
    let config = dir.join("c.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let movie = dir.join("movie.h5");
    let png = dir.join("png");
    let out = common::granseg(&[
        "movie",
        config.to_str().unwrap(),
        "-o",
        movie.to_str().unwrap(),
        "--cycles",
        "3",
        "--png",
        png.to_str().unwrap(),
        "-q",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = H5Reader::open(&movie).unwrap();
    let shape = r.shape("frames").unwrap();
    // three cycles at 15 Hz and 1077 fps (the net velocity's windows span two): 215 or 216 frames
    assert!((215..=216).contains(&shape[0]), "{shape:?}");
    assert_eq!(r.shape("truth/ids").unwrap(), shape);
    assert_eq!(r.read_vec::<f64>("time").unwrap().len(), shape[0]);
    assert_eq!(r.units("time").unwrap(), "s");
    assert_eq!(r.units("phase").unwrap(), "rad");
    assert_eq!(std::fs::read_dir(&png).unwrap().count(), shape[0]);
    let tracks = dir.join("tracks.h5");
    let out = common::granseg(&["track", movie.to_str().unwrap(), "--validate", "-o", tracks.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}{stdout}", String::from_utf8_lossy(&out.stderr));
    let last = stdout.lines().last().unwrap();
    assert!(last.starts_with("wall layer: v_small "), "{last}");
    let purity: f64 = last.split("track purity ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(purity > 90.0, "{last}");
    for truth in last.split("(truth ").skip(1) {
        let v: f64 = truth.split(')').next().unwrap().parse().unwrap();
        assert!(v.is_finite() && v.abs() < 1000.0, "{last}");
    }
    assert!(stdout.contains("truth, every stay in the layer of the four walls: v_small "), "{stdout}");
    let band =
        stdout.lines().find(|l| l.contains("the layer 10 % narrower / wider: v_small ")).expect("the layer's band");
    let values: Vec<f64> =
        band.split(": ").nth(1).unwrap().split(['/', ',', ' ']).filter_map(|w| w.parse().ok()).collect();
    assert_eq!(values.len(), 4, "{band}");
    assert!(values.iter().all(|v| v.is_finite() && v.abs() < 1000.0), "{band}");
    let t = H5Reader::open(&tracks).unwrap();
    let v = t.read_vec::<f64>("wall_layer/mean_vertical_velocity_small").unwrap();
    assert!(v[0].is_finite() && v[0].abs() < 1.0, "{v:?} m/s");
    let n = t.read_vec::<u32>("tracks/id").unwrap().len();
    assert!(n > 100, "{n} track points");
    for name in ["tracks/frame", "tracks/x", "tracks/z", "tracks/species"] {
        assert_eq!(t.shape(name).unwrap(), vec![n], "{name}");
    }
    assert_eq!(t.units("tracks/z").unwrap(), "m");
}

#[test]
fn a_frame_rate_too_low_to_link_is_refused_before_the_run() {
    let dir = scratch("fps");
    let config = dir.join("c.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let movie = dir.join("m.h5");
    let out = common::granseg(&["movie", config.to_str().unwrap(), "-o", movie.to_str().unwrap(), "--fps", "200"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--fps = 200") && err.contains("too low to link"), "{err}");
    assert!(!movie.exists());
}

/// A movie file with every attribute `granseg track` reads, dark frames, and `layout`.
fn write_dark_movie(path: &Path, layout: &str) {
    write_dark_movie_with_layer(path, layout, 1.19e-3);
}

/// [`write_dark_movie`] with the wall layer `layer_width_m`.
fn write_dark_movie_with_layer(path: &Path, layout: &str, layer_width_m: f64) {
    let (n, h, w) = (5usize, 40usize, 60usize);
    let f = H5Writer::create(path).unwrap();
    let root = f.root();
    root.dataset_shaped("frames", &vec![5u8; n * h * w], &[n, h, w], "1").unwrap();
    let t: Vec<f64> = (0..n).map(|k| k as f64 / 1077.0).collect();
    root.dataset("time", t.as_slice(), "s").unwrap();
    root.attr_str("layout", layout).unwrap();
    root.attr_str("view", "side").unwrap();
    for (name, v) in [
        ("fps", 1077.0),
        ("px_per_metre", 24.0 / 2.38e-3),
        ("u_min_m", 0.0),
        ("v_max_m", 0.004),
        ("d_large_m", 2.38e-3),
        ("d_small_m", 1.19e-3),
        ("container_lx_m", 0.025),
        ("container_ly_m", 0.025),
        ("layer_width_m", layer_width_m),
        ("frequency_hz", 15.0),
        ("amplitude_m", 0.005),
        ("aperture_na", 0.18),
        ("noise_sigma", 0.02),
        ("blur_sigma_px", 0.7),
        ("bar_half_width_rad", 0.5),
        ("shininess", 25.0),
        ("spot_gain", 0.6),
        ("ambient", 0.05),
        ("lambert_gain", 0.3),
        ("background", 0.02),
    ] {
        root.attr_f64(name, v).unwrap();
    }
    f.finish().unwrap();
}

#[test]
fn a_file_of_the_wrong_layout_and_an_empty_wall_layer_exit_2() {
    let dir = scratch("bad");
    let wrong = dir.join("wrong.h5");
    write_dark_movie(&wrong, "granseg run 1");
    let out = common::granseg(&["track", wrong.to_str().unwrap(), "--validate"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("layout = \"granseg run 1\""), "{err}");

    let empty = dir.join("empty.h5");
    write_dark_movie(&empty, "granseg movie 1");
    let out = common::granseg(&["track", empty.to_str().unwrap(), "--validate"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("empty wall layer: 0 links in 5 frames"), "{err}");

    // a layer of the whole container is not a wall layer
    let out = common::granseg(&["track", empty.to_str().unwrap(), "--validate", "--layer-width-dl", "1e3"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--layer-width-dl = 1000: must be in [0, 5]"), "{err}");

    // a movie file whose wall layer is the whole container (0.1 m, 42 d_L)
    let wide = dir.join("wide.h5");
    write_dark_movie_with_layer(&wide, "granseg movie 1", 0.1);
    let out = common::granseg(&["track", wide.to_str().unwrap(), "--validate"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`layer_width_m` = 0.1 is 42.0") && err.contains("must be at most 5"), "{err}");

    // not an HDF5 file at all
    let text = dir.join("text.h5");
    std::fs::write(&text, "not hdf5").unwrap();
    let out = common::granseg(&["track", text.to_str().unwrap(), "-o", dir.join("t.h5").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}
