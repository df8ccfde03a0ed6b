//! `--max-pixels`: the one limit a user raises on the command line; the limits themselves and
//! their defaults live in `ld_core::limits`.

use clap::Args;
use ld_core::Limits;
use ld_core::limits::DEFAULT_MAX_PIXELS;

/// The limits flags of the commands that read photos, scenes or plans.
#[derive(Debug, Args, Clone, Copy)]
pub struct LimitArgs {
    /// Pixel budget (H × W) of photos, scenes and plan canvases; raise it for larger inputs
    /// (memory grows with it: see the README's limits).
    #[arg(long, default_value_t = DEFAULT_MAX_PIXELS, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_pixels: u64,
}

impl LimitArgs {
    /// The readers' limits these flags ask for.
    pub fn limits(&self) -> Limits {
        Limits::with_max_pixels(self.max_pixels)
    }
}
