//! stage: post — rendering results.

use plotters::backend::DrawingBackend;
use plotters::prelude::{BitMapBackend, DrawingAreaErrorKind};

pub mod map;
pub mod plot;

/// The drawing library's error for a PNG drawn in memory and written to a file: drawing
/// into the bitmap, encoding the image or writing the file (it holds the image encoder's
/// or the file system's error).
pub type DrawingError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Why an image could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum DrawError {
    /// The drawing library failed.
    #[error(transparent)]
    Drawing(#[from] DrawingError),
    /// The font shipped in `assets/` could not be loaded.
    #[error("the shipped font assets/DejaVuSans.ttf could not be loaded")]
    Font,
}
