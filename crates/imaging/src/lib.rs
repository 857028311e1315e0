//! Synthetic imaging of sphere packings and the paper's particle counter (Schröter et al.,
//! PRE 74, 011307, 2006, §IV A). Knows no physics types: plain spheres and a camera go in.
//!
//! **Key design choice: the counter is tested against images whose truth is known exactly.** The
//! renderer produces, for one orthographic view, the two images the experiment takes (point light:
//! a spot at each visible sphere's centre; diffuse light: shaded disks) and an id buffer saying
//! which sphere every pixel shows. The counter sees only the two images; [`validate`] compares its
//! output with the id buffer, and with the height rule of the segregation measure.
//!
//! Code map:
//! - [`geometry`]: [`Sphere`], [`Container`], [`Sizes`], [`Camera`] (top, bottom, side views);
//! - [`render`](mod@render): z-buffer rasteriser of sphere disks, illuminations, seeded noise, blur and
//!   uneven illumination, [`IdBuffer`];
//! - [`counter`]: spots → candidates → template correlation → [`Detection`]s, annotated PNG;
//! - [`validate`]: false positives, misses, misclassifications, count error; n_t, n_b from images
//!   versus heights; [`validate_state`] does all of it for one state in one call. A sphere is
//!   visible when at least half of its point-light spot shows ([`TruthParticle`]);
//! - [`calibrate`](mod@calibrate): the paper's calibration of the height rule's cutoffs against the
//!   image counts (mismatch over a grid of cutoffs, optimum, bootstrap over runs);
//! - [`packing`]: random deposited packings for tests and demos;
//! - [`movie`](mod@movie): frames of the high-speed camera (one bar-lit image per frame, a fixed
//!   focus plane and a depth of field) with their id buffers;
//! - [`track`](mod@track): particle tracking on movie frames (detection, small/large, Crocker–Grier
//!   linking with prediction and memory), wall-layer velocities, and their validation against
//!   the id buffers;
//! - [`io`]: CSV and PNG formats.
#![deny(missing_docs)]

pub mod calibrate;
pub mod counter;
pub mod error;
pub mod geometry;
pub mod io;
pub mod movie;
pub mod packing;
pub mod render;
pub mod track;
pub mod validate;

pub use calibrate::{
    COVER_DISK_RADII, Calibration, CalibrationState, CutoffGrid, GroupComparison, MAX_LARGE_MONOLAYERS, Objective,
    TopRule, calibrate, cover_depth, large_monolayers,
};
pub use counter::{
    CorrelationMethod, Counter, CounterConfig, DISK_EROSION_BASE_PX, DISK_EROSION_PER_SMALL_RADIUS, Detection,
    SMALL_SPOT_THRESHOLD_FRACTION, Templates, annotate, class_counts,
};
pub use error::{Error, Result};
pub use geometry::{Camera, Container, SizeClass, Sizes, Sphere, View};
pub use render::{
    DiffuseLight, FOCUS_NEAREST_FRACTION, IdBuffer, Illumination, Imperfections, MAX_BLUR_SIGMA_PX,
    MAX_RADIUS_IMAGE_SIZES, NO_ID, Optics, PointLight, RenderOptions, Rendered, render,
};
pub use validate::{
    DISK_VISIBLE_FRACTION, HeightRule, ImageValidation, SPOT_VISIBLE_FRACTION, StateValidation, TopBottom,
    TruthParticle, disk_visible_fraction, height_rule_counts, spot_visible_fraction, validate_detections,
    validate_state, validate_state_by_disk, visible_truth, visible_truth_by_disk,
};
