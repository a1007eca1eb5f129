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
