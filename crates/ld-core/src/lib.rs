//! ld-core: the image space of layered-depth.
//!
//! A `scene.npz` (photo, depth, panoptic segmentation) goes in; out comes a plan of N opaque
//! strokes in k colours and the order to draw them, following *Stroke-based Rendering and
//! Planning for Robotic Performance of Artistic Drawing* (Ilinkin, Song, Kim): Algorithm 2
//! ([`planner`]) over predictions ([`predictions`]), seeds ([`seeds`]), depth frames
//! (Algorithm 1, [`frames`]), strokes ([`strokes`]) and rendering ([`render`]).
//!
//! By default the strokes are *fitted* ([`painter`]): each seed's stroke is the variant that
//! lowers the painting's error most ([`variants`]), judged over its exact footprint
//! ([`footprint`], [`painting_error`]), moved within its superpixel when none lowers it
//! ([`alternatives`]); then a refinement pass, in the drawing order, recolours, reshapes or
//! replaces strokes and refits the palette to where its colours show ([`refine`]). Every
//! stroke keeps its prediction, frame and place in the order. `stroke_method = plain` gives
//! the paper's strokes.
//!
//! The scene's contract (contract 1, `scene.npz`) is [`scene`]: [`Scene::from_arrays`] checks
//! every rule of it. The plan (contract 2) is [`plan`]: [`PlanParams::validate`] checks every
//! parameter range.
//!
//! The modules are layered, each importing only from the layers below it: leaves that import
//! nothing of the crate above them ([`error`], [`color`], [`rng`], [`params`] — the values a
//! plan's parameters and meta hold — the text drawing of the pictures, and the plan's data,
//! [`plan`]); the algorithms ([`palette`], [`seeds`], [`frames`], [`strokes`], [`painter`],
//! [`refine`], [`orders`], [`cell_order`], [`overdraw`], …); the [`planner`] that strings them
//! together; and what reads plans ([`evaluation`], [`comparison`], the exports).
//!
//! ```
//! use ld_core::{PlanParams, metrics, plan_scene, synthetic};
//!
//! // A 96 × 72 scene: a round thing in front of sky and ground.
//! let scene = synthetic::scene(96, 72);
//! let params = PlanParams {
//!     n: 300,
//!     k: Some(4),
//!     ..PlanParams::default()
//! };
//! let painting = plan_scene(&scene, &params, &mut |_stage, _done, _total| {})?;
//! assert_eq!(painting.plan.strokes.len(), 300);
//! assert!(painting.plan.meta.palette.len() <= 4);
//! // The thing is painted first: its silhouette before any of the backdrop.
//! assert_eq!(painting.plan.strokes[0].segment, 1);
//! let mae = metrics::mae(&painting.image.data, &scene.image);
//! assert!(mae < 40.0, "MAE {mae}");
//! # Ok::<(), ld_core::CoreError>(())
//! ```

pub mod alternatives;
pub mod artifacts;
pub mod atomic;
pub mod cell_order;
pub mod chart;
pub mod color;
pub mod comparison;
pub mod coverage;
mod css_colors;
mod draw;
pub mod error;
pub mod evaluation;
pub mod footprint;
pub mod frames;
pub mod gcode;
pub mod importance;
mod layers;
pub mod limits;
mod mcap_fields;
pub mod metrics;
mod named;
pub mod orders;
pub mod overdraw;
pub mod painter;
pub mod painting_error;
pub mod palette;
pub mod params;
pub mod pen_choice;
pub mod pen_file;
pub mod pens;
pub mod photo;
pub mod plan;
pub mod plan_io;
pub mod planner;
pub mod plotter;
pub mod predictions;
pub mod reference;
pub mod refine;
pub mod render;
pub mod rng;
pub mod scene;
pub mod seeds;
pub mod semantic;
pub mod strokes;
pub mod svg;
pub mod synthetic;
pub mod variants;
pub mod wall_clock;

pub use error::{CoreError, Result};
pub use limits::Limits;
pub use params::{CellOrder, ColorSpace, Order, PaletteWeights};
pub use plan::{Plan, PlanMeta, PlanParams, Stroke};
pub use planner::{Painting, Stage, plan_scene};
pub use scene::{SCENE_KEYS, Scene, SceneArrays, SceneKey, Segment};
