//! [`TileRect`]: a rectangle of pixels, one tile (on its own, so errors can name a tile without
//! importing the tile plan that imports them).

use serde::Serialize;

/// A rectangle of pixels: one tile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct TileRect {
    /// Left pixel.
    pub x: u32,
    /// Top pixel.
    pub y: u32,
    /// Width (edge tiles may be narrower than the nominal tile).
    pub w: u32,
    /// Height (edge tiles may be shorter).
    pub h: u32,
}

impl std::fmt::Display for TileRect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "tile (x={}, y={}, w={}, h={})",
            self.x, self.y, self.w, self.h
        )
    }
}
