//! Photo crops from whole frames, the groups mapping, and the seeded choice of samples.

use std::collections::BTreeMap;

use dgmn_droplet::frame::{window_around, window_centred};
use dgmn_droplet::{FrameOptions, analyze_frame};
use ndarray::Array2;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{CropPlacement, DatasetError, ImageSource, LabelledImage, Skipped};

/// The stream of [`sub_seed`](crate::twosample::sub_seed) of the crop shifts of a frame: frame `name`'s shifts come from
/// `sub_seed(seed, CROP_STREAM, fnv1a(name))`.
pub const CROP_STREAM: u64 = 0x6372_6f70; // "crop"
/// The stream of the seeded choice of samples.
pub const SAMPLE_STREAM: u64 = 0x7361_6d70; // "samp"

/// Where a photo crop came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CropInfo {
    /// The crop's name: the photo's name, with `#k` for the `k`-th crop of a frame.
    pub name: String,
    /// The photo it was taken from.
    pub source: String,
    /// Its group (the frame's, or the photo's from the groups mapping, or the photo's name).
    pub group: String,
    /// The window `[x0, y0, width, height]` in the source, `None` for a photo used whole.
    pub window: Option<[usize; 4]>,
}

/// A photo crop and where it came from.
#[derive(Debug, Clone)]
pub struct PhotoCrop {
    /// Where it came from.
    pub info: CropInfo,
    /// The crop.
    pub image: Array2<f32>,
}

/// The photos as crops of one size.
#[derive(Debug, Clone)]
pub struct PreparedPhotos {
    /// The crops, in the photos' order, a frame's crops in their order.
    pub crops: Vec<PhotoCrop>,
    /// Photos that gave no crop (a frame without a main drop), with the reason.
    pub skipped: Vec<Skipped>,
}

/// The 64-bit FNV-1a hash of `s` (stable across versions and platforms).
pub fn fnv1a(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The window `[x0, y0, w, h]` of `img` as an owned image.
///
/// # Errors
/// [`DatasetError::InvalidOption`] for a window outside the image.
pub fn crop(img: &Array2<f32>, window: [usize; 4]) -> Result<Array2<f32>, DatasetError> {
    let [x0, y0, w, h] = window;
    let (rows, cols) = img.dim();
    if w == 0 || h == 0 || x0 + w > cols || y0 + h > rows {
        return Err(DatasetError::InvalidOption {
            name: "window",
            reason: format!("{window:?} is not inside a {cols}×{rows} image"),
        });
    }
    Ok(Array2::from_shape_fn((h, w), |(r, c)| {
        img[[y0 + r, x0 + c]]
    }))
}

/// The crops of the photos at `size = (rows, cols)` (see the [module docs](super)): a photo of
/// that size is one crop; a larger one is a frame, cut into `crops_per_frame` windows around its
/// main drop ([`analyze_frame`], then [`window_centred`] or, by `placement`, [`window_around`]
/// with a shift uniform in `±cols/8`,
/// `±rows/8` from `sub_seed(seed, CROP_STREAM, fnv1a(name))`), all in the frame's group. A photo
/// that cannot be read, and a frame without a main drop (or that cannot be analysed), is skipped
/// with the reason. Photos are read and cut in parallel (a frame is dropped once cut); the
/// result does not depend on the thread count.
///
/// # Errors
/// A photo smaller than `size` in either direction ([`DatasetError::PhotoTooSmall`]),
/// `crops_per_frame = 0`.
pub fn prepare_photos<P: ImageSource + ?Sized>(
    photos: &P,
    size: (usize, usize),
    crops_per_frame: usize,
    placement: CropPlacement,
    seed: u64,
) -> Result<PreparedPhotos, DatasetError> {
    if crops_per_frame == 0 {
        return Err(DatasetError::InvalidOption {
            name: "crops_per_frame",
            reason: "0 (at least one crop per frame)".into(),
        });
    }
    let sizes: Vec<Result<(usize, usize), String>> = (0..photos.len())
        .into_par_iter()
        .map(|i| photos.size(i))
        .collect();
    for (i, s) in sizes.iter().enumerate() {
        if let Ok((r, c)) = *s
            && (r < size.0 || c < size.1)
        {
            return Err(DatasetError::PhotoTooSmall {
                name: photos.name(i),
                size: (r, c),
                crop: size,
            });
        }
    }
    let per: Vec<Result<Vec<PhotoCrop>, Skipped>> = sizes
        .into_par_iter()
        .enumerate()
        .map(|(i, s)| {
            let skip = |reason: String| Skipped {
                side: "photos".into(),
                name: photos.name(i),
                reason,
            };
            s.map_err(|e| skip(format!("unreadable: {e}")))?;
            let image = photos
                .load(i)
                .map_err(|e| skip(format!("unreadable: {e}")))?;
            crate::check_image(&image, "image").map_err(|e| skip(e.to_string()))?;
            let p = LabelledImage {
                name: photos.name(i),
                image,
                group: photos.group(i),
            };
            photo_crops(&p, size, crops_per_frame, placement, seed)
        })
        .collect();
    let (mut crops, mut skipped) = (Vec::new(), Vec::new());
    for r in per {
        match r {
            Ok(c) => crops.extend(c),
            Err(s) => skipped.push(s),
        }
    }
    Ok(PreparedPhotos { crops, skipped })
}

fn photo_crops(
    p: &LabelledImage,
    size: (usize, usize),
    k: usize,
    placement: CropPlacement,
    seed: u64,
) -> Result<Vec<PhotoCrop>, Skipped> {
    let group = p.group.clone().unwrap_or_else(|| p.name.clone());
    if p.image.dim() == size {
        return Ok(vec![PhotoCrop {
            info: CropInfo {
                name: p.name.clone(),
                source: p.name.clone(),
                group,
                window: None,
            },
            image: p.image.clone(),
        }]);
    }
    let skip = |reason: String| Skipped {
        side: "photos".into(),
        name: p.name.clone(),
        reason,
    };
    let analysis = analyze_frame(&p.image, &FrameOptions::default())
        .map_err(|e| skip(format!("the frame cannot be analysed: {e}")))?;
    let Some(main) = analysis.main_drop() else {
        return Err(skip(format!(
            "no main drop found in the frame ({} object(s), none a drop away from the frame's edge)",
            analysis.objects.len()
        )));
    };
    let (h, w) = size;
    let (mx, my) = ((w / 8) as i64, (h / 8) as i64);
    let mut rng = crate::twosample::rng_for(seed, CROP_STREAM, fnv1a(&p.name));
    let mut out = Vec::with_capacity(k);
    for i in 0..k {
        let dx = rng.random_range(-mx..=mx);
        let dy = rng.random_range(-my..=my);
        let shift = (dx as isize, dy as isize);
        let window = match placement {
            CropPlacement::Centred => window_centred(&analysis, main, w, h, shift),
            CropPlacement::ClearOfNozzle => window_around(&analysis, main, w, h, shift),
        };
        let image = crop(&p.image, window).map_err(|e| skip(e.to_string()))?;
        out.push(PhotoCrop {
            info: CropInfo {
                name: format!("{}#{}", p.name, i + 1),
                source: p.name.clone(),
                group: group.clone(),
                window: Some(window),
            },
            image,
        });
    }
    Ok(out)
}

/// Parses a groups mapping: tab-separated lines `file<TAB>group`. A first line whose first
/// column is `file` is a header: its column `group` (or, in the InkJetDroplet `MANIFEST.tsv`
/// layout, `source_frame`) names the groups, and other columns are ignored; without a header
/// the first two columns are taken. Empty lines and lines starting with `#` are skipped. Keys
/// are the file names as written; [`group_of`] also matches by the last path component.
///
/// # Errors
/// [`DatasetError::Groups`] naming the line: a line with fewer columns than needed, an empty
/// file or group, a file listed twice with different groups, a header without a group column,
/// or no entry at all.
pub fn parse_groups(text: &str) -> Result<BTreeMap<String, String>, DatasetError> {
    let bad = |line: usize, reason: String| DatasetError::Groups { line, reason };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'))
        .peekable();
    let (mut file_col, mut group_col) = (0usize, 1usize);
    if let Some(&(n, first)) = lines.peek() {
        let cols: Vec<&str> = first.split('\t').map(str::trim).collect();
        if cols[0].eq_ignore_ascii_case("file") {
            file_col = 0;
            group_col = cols
                .iter()
                .position(|c| c.eq_ignore_ascii_case("group"))
                .or_else(|| {
                    cols.iter()
                        .position(|c| c.eq_ignore_ascii_case("source_frame"))
                })
                .ok_or_else(|| {
                    bad(
                        n,
                        format!("the header {cols:?} has no `group` or `source_frame` column"),
                    )
                })?;
            lines.next();
        }
    }
    let mut map = BTreeMap::new();
    for (n, l) in lines {
        let cols: Vec<&str> = l.split('\t').map(str::trim).collect();
        let need = file_col.max(group_col) + 1;
        if cols.len() < need {
            return Err(bad(
                n,
                format!(
                    "{} tab-separated column(s), {need} needed (file<TAB>group)",
                    cols.len()
                ),
            ));
        }
        let (f, g) = (cols[file_col], cols[group_col]);
        if f.is_empty() || g.is_empty() {
            return Err(bad(n, "an empty file name or group".into()));
        }
        if let Some(old) = map.insert(f.to_string(), g.to_string())
            && old != g
        {
            return Err(bad(
                n,
                format!("`{f}` is listed twice, in groups `{old}` and `{g}`"),
            ));
        }
    }
    if map.is_empty() {
        return Err(bad(0, "no `file<TAB>group` entry".into()));
    }
    Ok(map)
}

/// The group of the image `name` in `groups`: by its name as given, else by its last path
/// component (`frames/a.jpg` matches an entry `a.jpg`), else by an entry whose last path
/// component is the name's (`a.jpg` matches `small_samples/a.jpg`).
pub fn group_of(groups: &BTreeMap<String, String>, name: &str) -> Option<String> {
    let base = |s: &str| s.rsplit(['/', '\\']).next().unwrap_or(s).to_string();
    groups
        .get(name)
        .or_else(|| groups.get(&base(name)))
        .or_else(|| {
            groups
                .iter()
                .find(|(k, _)| base(k) == base(name))
                .map(|(_, v)| v)
        })
        .cloned()
}

/// A seeded order of `0..n` (Fisher–Yates from `sub_seed(seed, SAMPLE_STREAM, 0)`): the samples
/// are taken in this order until enough are usable.
pub(crate) fn sample_order(n: usize, seed: u64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = crate::twosample::rng_for(seed, SAMPLE_STREAM, 0);
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_from_a_manifest_and_plain_lines() {
        let manifest = "file\tsource_frame\tblob\tblob_bbox_px\n\
                        x1.png\tsmall/a.jpg\t0\t87x124\n\
                        x2.png\tsmall/a.jpg\t1\t26x26\n\
                        x3.png\tsmall/b.jpg\t0\t87x93\n";
        let g = parse_groups(manifest).unwrap();
        assert_eq!(g.len(), 3);
        assert_eq!(g["x2.png"], "small/a.jpg");
        assert_eq!(group_of(&g, "sub/x3.png").as_deref(), Some("small/b.jpg"));
        let plain = parse_groups("# comment\na.png\t1\n\nb.png\t2\r\n").unwrap();
        assert_eq!(plain["b.png"], "2");
        let by_base: BTreeMap<String, String> = [("dir/a.png".to_string(), "g".to_string())].into();
        assert_eq!(group_of(&by_base, "a.png").as_deref(), Some("g"));
        assert_eq!(group_of(&by_base, "c.png"), None);
    }

    #[test]
    fn bad_group_files_name_the_line() {
        for (text, line, needle) in [
            ("a.png\n", 1, "column"),
            ("a.png\t1\na.png\t2\n", 2, "twice"),
            ("file\tblob\nx.png\t0\n", 1, "source_frame"),
            ("", 0, "no"),
            ("a.png\t\n", 1, "empty"),
        ] {
            match parse_groups(text) {
                Err(DatasetError::Groups { line: l, reason }) => {
                    assert_eq!(l, line, "{text:?}: {reason}");
                    assert!(reason.contains(needle), "{text:?}: {reason}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn sample_order_is_a_seeded_permutation() {
        let a = sample_order(20, 1);
        let mut s = a.clone();
        s.sort_unstable();
        assert_eq!(s, (0..20).collect::<Vec<_>>());
        assert_eq!(a, sample_order(20, 1));
        assert_ne!(a, sample_order(20, 2));
        assert_ne!(fnv1a("a"), fnv1a("b"));
    }
}
