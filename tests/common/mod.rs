//! Shared by the integration tests that run whole spreading cases.

/// `quick` cut down to seconds per case: spheres only (Δt from PA12, ×10), a 0.4 mm domain.
pub const TINY: [&str; 9] = [
    "powder.fibres=false",
    "powder.pa12_mass_fraction=1",
    "domain.length_mm=0.4",
    "domain.bed_margin_mm=0.05",
    "powder.pile_length_mm=0.25",
    "powder.settle_max_time_ms=4",
    "output.interval_ms=0.5",
    "physics.dt_fraction=0.3",
    "roller.speed_mm_s=150",
];

/// The repository root (holding shaders/, screenshots/, ui/assets/): the manifest folder of
/// the package whose test this is — the root for the library's tests, one folder above
/// for ui/'s.
#[allow(dead_code)]
pub fn repo_dir() -> std::path::PathBuf {
    let manifest = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if manifest.join("shaders").is_dir() {
        return manifest;
    }
    manifest.parent().map(std::path::Path::to_path_buf).unwrap_or(manifest)
}
