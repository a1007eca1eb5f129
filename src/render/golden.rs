//! Golden-image checks: compare a rendered picture with a PNG under a stated tolerance;
//! on mismatch write `NAME.new.png` and `NAME.diff.png` next to the golden; with
//! `SPREADSCOPE_BLESS=1` in the environment write the golden instead.

use std::path::{Path, PathBuf};

use crate::render::offscreen::save_png;

/// The environment variable that re-blesses goldens when set to `1`.
pub const BLESS_ENV: &str = "SPREADSCOPE_BLESS";

/// How different two pictures may be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageTolerance {
    /// A pixel differs when any channel differs by more than this.
    pub channel_threshold: u8,
    /// At most this many pixels may differ.
    pub max_differing_pixels: usize,
}

/// How two same-sized pictures differ.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageDiff {
    /// Pixels with a channel difference above the threshold.
    pub differing_pixels: usize,
    /// Largest channel difference anywhere.
    pub max_channel_delta: u8,
    /// The expected picture faded to grey with differing pixels in red.
    pub diff_image: image::RgbaImage,
}

/// What a golden check did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoldenOutcome {
    /// Within tolerance (`differing_pixels` beyond the threshold).
    Matched {
        /// Pixels beyond the channel threshold.
        differing_pixels: usize,
    },
    /// The golden was (re)written.
    Blessed,
}

/// Why a golden check failed.
#[derive(Debug, thiserror::Error)]
pub enum GoldenError {
    /// No golden yet.
    #[error("golden {0} is missing; run the tests with {BLESS_ENV}=1 to create it")]
    Missing(PathBuf),
    /// Sizes differ.
    #[error("golden {path} is {expected:?}, the render is {actual:?} (wrote {new})")]
    Size {
        /// The golden.
        path: PathBuf,
        /// Its size.
        expected: (u32, u32),
        /// The render's size.
        actual: (u32, u32),
        /// Where the render was written.
        new: PathBuf,
    },
    /// Too many pixels differ.
    #[error(
        "{path}: {differing} pixels differ by more than {threshold} (allowed {allowed}, \
         largest difference {max_delta}); wrote {new} and {diff}"
    )]
    Differs {
        /// The golden.
        path: PathBuf,
        /// Differing pixels.
        differing: usize,
        /// The channel threshold.
        threshold: u8,
        /// Allowed differing pixels.
        allowed: usize,
        /// Largest channel difference.
        max_delta: u8,
        /// Where the render was written.
        new: PathBuf,
        /// Where the diff was written.
        diff: PathBuf,
    },
    /// A PNG could not be read or written.
    #[error("golden file {path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// Compares two same-sized pictures (`None` when the sizes differ).
pub fn compare_images(
    actual: &image::RgbaImage,
    expected: &image::RgbaImage,
    channel_threshold: u8,
) -> Option<ImageDiff> {
    if actual.dimensions() != expected.dimensions() {
        return None;
    }
    let mut diff_image = image::RgbaImage::new(expected.width(), expected.height());
    let (mut differing, mut max_delta) = (0, 0u8);
    for ((a, e), d) in actual.pixels().zip(expected.pixels()).zip(diff_image.pixels_mut()) {
        let delta = (0..4).map(|k| a.0[k].abs_diff(e.0[k])).max().unwrap_or(0);
        max_delta = max_delta.max(delta);
        if delta > channel_threshold {
            differing += 1;
            d.0 = [255, 0, 0, 255];
        } else {
            let grey = (u16::from(e.0[0]) + u16::from(e.0[1]) + u16::from(e.0[2])) / 3;
            let faded = (180 + grey / 4) as u8;
            d.0 = [faded, faded, faded, 255];
        }
    }
    Some(ImageDiff {
        differing_pixels: differing,
        max_channel_delta: max_delta,
        diff_image,
    })
}

/// `dir/NAME.png` → `dir/NAME.SUFFIX.png`.
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("golden");
    path.with_file_name(format!("{stem}.{suffix}.png"))
}

/// True when the environment asks to re-bless goldens.
pub fn blessing() -> bool {
    std::env::var(BLESS_ENV).is_ok_and(|v| v == "1")
}

/// Checks `actual` against the golden PNG at `path` (or writes it when blessing).
pub fn check_golden(actual: &image::RgbaImage, path: &Path, tol: ImageTolerance) -> Result<GoldenOutcome, GoldenError> {
    let io = |p: &Path, e: String| GoldenError::Io {
        path: p.to_path_buf(),
        message: e,
    };
    let (new, diff) = (sibling(path, "new"), sibling(path, "diff"));
    if blessing() {
        save_png(actual, path).map_err(|e| io(path, e.to_string()))?;
        for stale in [&new, &diff] {
            // Leftovers of an earlier mismatch; absent is fine.
            let _ = std::fs::remove_file(stale);
        }
        return Ok(GoldenOutcome::Blessed);
    }
    if !path.exists() {
        return Err(GoldenError::Missing(path.to_path_buf()));
    }
    let expected = image::open(path).map_err(|e| io(path, e.to_string()))?.to_rgba8();
    let Some(d) = compare_images(actual, &expected, tol.channel_threshold) else {
        save_png(actual, &new).map_err(|e| io(&new, e.to_string()))?;
        return Err(GoldenError::Size {
            path: path.to_path_buf(),
            expected: expected.dimensions(),
            actual: actual.dimensions(),
            new,
        });
    };
    if d.differing_pixels > tol.max_differing_pixels {
        save_png(actual, &new).map_err(|e| io(&new, e.to_string()))?;
        save_png(&d.diff_image, &diff).map_err(|e| io(&diff, e.to_string()))?;
        return Err(GoldenError::Differs {
            path: path.to_path_buf(),
            differing: d.differing_pixels,
            threshold: tol.channel_threshold,
            allowed: tol.max_differing_pixels,
            max_delta: d.max_channel_delta,
            new,
            diff,
        });
    }
    Ok(GoldenOutcome::Matched {
        differing_pixels: d.differing_pixels,
    })
}
