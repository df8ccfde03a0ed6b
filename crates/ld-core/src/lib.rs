//! ld-core: the image space of layered-depth.
//!
//! A `scene.npz` (photo, depth, panoptic segmentation) goes in; out comes a plan of N opaque
//! strokes in k colours and the order to draw them, following *Stroke-based Rendering and
//! Planning for Robotic Performance of Artistic Drawing* (Ilinkin, Song, Kim): Algorithm 2
//! ([`planner`]) over predictions ([`predictions`]), seeds ([`seeds`]), depth frames
//! (Algorithm 1, [`frames`]), strokes ([`strokes`]) and rendering ([`render`]).

pub mod artifacts;
pub mod atomic;
pub mod color;
pub mod error;
pub mod frames;
pub mod gcode;
pub mod metrics;
mod named;
pub mod orders;
pub mod palette;
pub mod plan;
pub mod plan_io;
pub mod planner;
pub mod plotter;
pub mod predictions;
pub mod reference;
pub mod render;
pub mod rng;
pub mod scene;
pub mod seeds;
pub mod semantic;
pub mod strokes;
pub mod svg;
pub mod synthetic;

pub use error::{CoreError, Result};
pub use orders::Order;
pub use palette::ColorSpace;
pub use plan::{Plan, PlanMeta, PlanParams, Stroke};
pub use planner::{Painting, Stage, plan_scene};
pub use scene::{Scene, Segment};
