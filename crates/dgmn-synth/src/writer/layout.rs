//! Where the files of a dataset live, how complete samples are recognised, and how a
//! sample's images are encoded and written.

use std::fs;
use std::path::{Path, PathBuf};

use dgmn_io::{BitDepth, PngCompression};
use ndarray::Array2;

use super::error::{Context, Result};
use super::lock::{self, Role, WriterLock};
use super::scale;
use crate::manifest;
use crate::{DatasetInfo, Identity};

/// How the images of a dataset are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Png {
    /// The bit depth of both images (part of the dataset's identity).
    pub depth: BitDepth,
    /// The deflate setting (the pixels are the same whichever is chosen).
    pub compression: PngCompression,
}

impl Png {
    /// The bit depth as a number (8 or 16).
    pub fn bits(&self) -> u8 {
        match self.depth {
            BitDepth::Eight => 8,
            BitDepth::Sixteen => 16,
        }
    }

    /// One image's PNG bytes.
    pub(super) fn encode(&self, img: &Array2<f32>) -> Result<Vec<u8>> {
        let (mut samples, mut out) = (Vec::new(), Vec::new());
        dgmn_io::encode_png_with(img, self.depth, self.compression, &mut samples, &mut out)?;
        Ok(out)
    }
}

/// One worker's PNG buffers.
#[derive(Default)]
pub(super) struct Buffers {
    samples: Vec<u8>,
    sharp_png: Vec<u8>,
    degraded_png: Vec<u8>,
}

impl Buffers {
    /// Encode and write sample `i` (degraded first, sharp last).
    pub(super) fn write(
        &mut self,
        layout: &Layout,
        i: u64,
        sharp: &Array2<f32>,
        degraded: &Array2<f32>,
        png: Png,
    ) -> Result<()> {
        let Png { depth, compression } = png;
        let samples = &mut self.samples;
        dgmn_io::encode_png_with(sharp, depth, compression, samples, &mut self.sharp_png)?;
        dgmn_io::encode_png_with(
            degraded,
            depth,
            compression,
            samples,
            &mut self.degraded_png,
        )?;
        dgmn_io::write_atomic(layout.degraded(i), &self.degraded_png)?;
        dgmn_io::write_atomic(layout.sharp(i), &self.sharp_png)?;
        Ok(())
    }
}

/// Create the directories (the PNG folders when `png_dirs`) and write or check
/// `dataset.toml`. Called with the setup lock held ([`lock::setup`]).
pub(super) fn prepare_dataset(
    layout: &Layout,
    info: &DatasetInfo,
    png_dirs: bool,
) -> Result<Identity> {
    let out = &layout.root;
    let path = out.join("dataset.toml");
    let existing = match fs::read_to_string(&path) {
        Ok(t) => Some(t),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e).ctx(|| format!("cannot read {}", path.display())),
    };
    let files = if existing.is_none() {
        layout.count_dataset_files()?
    } else {
        0
    };
    let identity = info.check_identity(&out.display().to_string(), existing.as_deref(), files)?;
    let mut dirs = vec![out.to_path_buf()];
    if png_dirs {
        dirs.extend([out.join("sharp"), out.join("degraded")]);
    }
    for d in dirs {
        fs::create_dir_all(&d).ctx(|| format!("cannot create {}", d.display()))?;
    }
    if identity == Identity::New {
        dgmn_io::write_atomic(&path, info.to_toml()?.as_bytes())?;
    }
    Ok(identity)
}

/// Where the files of a dataset live, and how complete ones are recognised.
pub(super) struct Layout {
    pub(super) root: PathBuf,
    pub(super) size: usize,
    pub(super) bits: u8,
}

impl Layout {
    /// The sharp image of sample `i`.
    pub(super) fn sharp(&self, i: u64) -> PathBuf {
        self.root.join("sharp").join(crate::file_name(i))
    }

    /// The degraded image of sample `i`.
    pub(super) fn degraded(&self, i: u64) -> PathBuf {
        self.root.join("degraded").join(crate::file_name(i))
    }

    /// Sample images and manifests already in the directory (for the
    /// identity check when `dataset.toml` is missing).
    fn count_dataset_files(&self) -> Result<u64> {
        let mut n = 0u64;
        for (dir, ext) in [
            (self.root.clone(), ".csv"),
            (self.root.join("sharp"), ".png"),
            (self.root.join("degraded"), ".png"),
        ] {
            let entries = match fs::read_dir(&dir) {
                Ok(e) => e,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(e).ctx(|| format!("listing {}", dir.display())),
            };
            for entry in entries {
                let entry = entry.ctx(|| format!("listing {}", dir.display()))?;
                if let Some(name) = entry.file_name().to_str()
                    && !dgmn_io::is_temporary_name(name)
                    && ((ext == ".png" && name.ends_with(".png"))
                        || (ext == ".csv"
                            && name.starts_with("manifest")
                            && name.ends_with(".csv"))
                        || (ext == ".csv" && name.starts_with("shard-") && name.ends_with(".tar")))
                {
                    n += 1;
                }
            }
        }
        Ok(n)
    }

    /// Remove the temporaries left by a killed or stopped writer of what `role` owns: a whole
    /// run (or `--index`) owns every file, shard `K/M` its samples and its manifest part.
    /// Only files under the locks this run holds are owned, so no live writer's temporary is
    /// touched ([`lock::remove_stray`]).
    pub(super) fn remove_stray_temporaries(&self, role: Role, lock: &WriterLock) -> Result<()> {
        let owns_sample = |target: &str| match role {
            Role::Shard(s) => target
                .strip_suffix(".png")
                .and_then(|stem| stem.parse::<u64>().ok())
                .is_some_and(|i| s.contains(i)),
            Role::Whole | Role::Merge => true,
        };
        for sub in ["sharp", "degraded"] {
            lock::remove_stray(&self.root.join(sub), lock.held(), owns_sample)?;
        }
        let part = match role {
            Role::Shard(s) => Some(manifest::part_file_name(s)),
            Role::Whole | Role::Merge => None,
        };
        lock::remove_stray(&self.root, lock.held(), |target| match &part {
            Some(p) => target == p,
            None => target != "dataset.toml" && target != scale::LAYOUT_FILE,
        })?;
        Ok(())
    }

    /// Whether sample `i` may be kept: both files pass
    /// [`crate::verify::check_sample_png`] (every byte read, every chunk
    /// CRC checked).
    pub(super) fn is_complete(&self, i: u64) -> bool {
        self.file_ok(&self.degraded(i)) && self.file_ok(&self.sharp(i))
    }

    fn file_ok(&self, path: &Path) -> bool {
        match fs::read(path) {
            Ok(bytes) => crate::verify::check_sample_png(
                &path.display().to_string(),
                &bytes,
                self.size,
                self.bits,
            )
            .is_ok(),
            Err(_) => false,
        }
    }
}
