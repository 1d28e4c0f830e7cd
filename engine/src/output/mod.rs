//! stage: output — the run's result files (layout in `docs/output.md`).
//!
//! One HDF5 file per run (`result.h5`), grown one frame group at a time through
//! hdf5-pure's in-place editor, plus two XDMF descriptions beside it
//! (`particles.xdmf`, `walls.xdmf`) that ParaView opens as time series.
//!
//! [`ResultWriter`] is what the simulation calls; [`read_wall_info`],
//! [`read_wall_frame`] and [`list_meshes`] are what post-processing reads back.

mod hdf5;
mod xdmf;

pub use self::hdf5::{
    list_meshes, read_status, read_wall_frame, read_wall_info, OutputError, ParticleFrame,
    ResultWriter, StatusSeries, WallFrame, WallGeometry, WallSeries, FORMAT_VERSION,
    PARTICLES_XDMF, RESULT_FILE, WALLS_XDMF,
};
pub use self::xdmf::{
    BREAKAGE_NAMES, COMPACTION, HEAT_RECEIVED_NAMES, REMOVED_MASS_ATTRITION, SURFACE_HEATING_NAMES,
    WALL_TEMPERATURE,
};
pub mod checkpoint;

/// Unit of a per-triangle wall quantity (`thermogran map --quantity`, the HDF5 `units`).
pub fn wall_quantity_unit(quantity: &str) -> &'static str {
    match quantity {
        "temperature" => "K",
        "heat_flux" => "W/m²",
        "heat_received_total" | "conduction" => "J",
        "normal_load" => "N",
        "pressure" => "Pa",
        _ => "",
    }
}

pub mod csv;

/// The text of `docs/output.md`, for the tests that keep it complete.
#[cfg(test)]
pub(crate) const OUTPUT_DOC: &str = include_str!("../../../docs/output.md");

/// Whether `text` holds `name` as a whole word (not as part of a longer identifier).
#[cfg(test)]
pub(crate) fn has_word(text: &str, name: &str) -> bool {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    text.match_indices(name).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + name.len()..].chars().next();
        !before.is_some_and(ident) && !after.is_some_and(ident)
    })
}
