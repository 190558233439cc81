//! Random droplets for dataset generation, deterministic in `(seed, index)`.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::spec::{BrightSpot, DropletSpec, MAX_SIDE, Satellite, Shape};
use crate::{DropletError, Result};

/// The splitmix64 finaliser (Steele, Lea & Flood 2014; Vigna): a bijective 64-bit mixer.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of sample `index` of a run seeded with `seed`:
/// `splitmix64(splitmix64(seed) ^ splitmix64(index ^ 0xD1B5_4A32_D192_ED03))`.
/// Independent of thread count and order of generation.
pub fn sample_seed(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ splitmix64(index ^ 0xD1B5_4A32_D192_ED03))
}

/// Ranges from which [`DropletSpec::random`] draws. Every `(lo, hi)` pair is a closed range
/// drawn uniformly (`lo == hi` gives a fixed value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomDropletConfig {
    /// Image height (rows), default 230.
    pub height: usize,
    /// Image width (columns), default 230.
    pub width: usize,
    /// Shapes drawn with equal probability (default all three).
    pub shapes: Vec<Shape>,
    /// Image scale in pixels per micrometre. Default **4.0 px/µm**: the paper does not state
    /// its scale; with it the paper's 12–26 µm droplets are 48–104 px across, which leaves room
    /// in a 230×230 crop for blurred edges "exceeding 30 pixels" (paper, Fig. 2) and for the
    /// largest blur kernels of Table 3. Change it to match your optics.
    pub px_per_um: f64,
    /// Main drop diameter range in µm (default 12–26, the paper's OLED droplets).
    pub diameter_um: (f64, f64),
    /// Flight angle range in degrees (default 80°–100°, the paper's vertical flight).
    pub angle_deg: (f64, f64),
    /// Minimum distance (px) between the silhouette's bounding box and the image border, when
    /// it fits (default 8).
    pub margin_px: f64,
    /// Tail length beyond the drop, in multiples of D (default 0.4–1.0).
    pub tail_length: (f64, f64),
    /// Tail root width as a fraction of D (default 0.15–0.4).
    pub tail_width: (f64, f64),
    /// Tail tip radius as a fraction of the root radius (default 0.1–0.5).
    pub tail_tip_ratio: (f64, f64),
    /// Number of satellites for [`Shape::Satellites`], inclusive range (default 1–3).
    pub satellite_count: (usize, usize),
    /// Satellite diameter as a fraction of D (default 0.15–0.4).
    pub satellite_diameter_ratio: (f64, f64),
    /// Gap between successive drops' surfaces along the axis, as a fraction of D (default
    /// 0.2–0.8).
    pub satellite_gap_ratio: (f64, f64),
    /// Largest sideways offset of a satellite from the axis, as a fraction of D (default 0.05).
    pub satellite_lateral_ratio: f64,
    /// Background level range (default 0.85–0.95).
    pub background: (f32, f32),
    /// Droplet level range (default 0.05–0.2).
    pub droplet: (f32, f32),
    /// Probability of a bright central spot (default 0: the DGMN ideal is a flat silhouette).
    pub spot_probability: f64,
    /// Spot diameter as a fraction of D (default 0.15–0.35).
    pub spot_diameter_ratio: (f64, f64),
    /// Spot level range (default 0.5–0.9).
    pub spot_level: (f32, f32),
}

impl Default for RandomDropletConfig {
    fn default() -> Self {
        RandomDropletConfig {
            height: 230,
            width: 230,
            shapes: Shape::ALL.to_vec(),
            px_per_um: 4.0,
            diameter_um: (12.0, 26.0),
            angle_deg: (80.0, 100.0),
            margin_px: 8.0,
            tail_length: (0.4, 1.0),
            tail_width: (0.15, 0.4),
            tail_tip_ratio: (0.1, 0.5),
            satellite_count: (1, 3),
            satellite_diameter_ratio: (0.15, 0.4),
            satellite_gap_ratio: (0.2, 0.8),
            satellite_lateral_ratio: 0.05,
            background: (0.85, 0.95),
            droplet: (0.05, 0.2),
            spot_probability: 0.0,
            spot_diameter_ratio: (0.15, 0.35),
            spot_level: (0.5, 0.9),
        }
    }
}

fn check_range(name: &'static str, (lo, hi): (f64, f64), min: f64, max: f64) -> Result<()> {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= min && hi <= max) {
        return Err(DropletError::InvalidParameter {
            name,
            detail: format!("range ({lo}, {hi}) must be finite, ordered and within [{min}, {max}]"),
        });
    }
    Ok(())
}

impl RandomDropletConfig {
    /// Check all ranges.
    pub fn validate(&self) -> Result<()> {
        if self.height == 0 || self.width == 0 || self.height > MAX_SIDE || self.width > MAX_SIDE {
            return Err(DropletError::InvalidParameter {
                name: "image size",
                detail: format!(
                    "{}×{} (each side must be 1..={MAX_SIDE})",
                    self.height, self.width
                ),
            });
        }
        if self.shapes.is_empty() {
            return Err(DropletError::InvalidParameter {
                name: "shapes",
                detail: "the list of shapes is empty".into(),
            });
        }
        if !(self.px_per_um.is_finite() && self.px_per_um > 0.0) {
            return Err(DropletError::InvalidParameter {
                name: "px_per_um",
                detail: format!("{} (must be positive)", self.px_per_um),
            });
        }
        check_range("diameter_um", self.diameter_um, f64::MIN_POSITIVE, 1e6)?;
        check_range("angle_deg", self.angle_deg, -1e6, 1e6)?;
        check_range("margin_px", (self.margin_px, self.margin_px), 0.0, 1e6)?;
        check_range("tail_length", self.tail_length, 0.0, 1e3)?;
        check_range("tail_width", self.tail_width, f64::MIN_POSITIVE, 1.0)?;
        check_range("tail_tip_ratio", self.tail_tip_ratio, 0.0, 1.0)?;
        let (c0, c1) = self.satellite_count;
        if c0 > c1 || c1 > 64 {
            return Err(DropletError::InvalidParameter {
                name: "satellite_count",
                detail: format!("range ({c0}, {c1}) must be ordered and at most 64"),
            });
        }
        check_range(
            "satellite_diameter_ratio",
            self.satellite_diameter_ratio,
            f64::MIN_POSITIVE,
            10.0,
        )?;
        check_range("satellite_gap_ratio", self.satellite_gap_ratio, 0.0, 100.0)?;
        check_range(
            "satellite_lateral_ratio",
            (self.satellite_lateral_ratio, self.satellite_lateral_ratio),
            0.0,
            100.0,
        )?;
        let f = |(a, b): (f32, f32)| (a as f64, b as f64);
        check_range("background", f(self.background), 0.0, 1.0)?;
        check_range("droplet", f(self.droplet), 0.0, 1.0)?;
        check_range(
            "spot_probability",
            (self.spot_probability, self.spot_probability),
            0.0,
            1.0,
        )?;
        check_range(
            "spot_diameter_ratio",
            self.spot_diameter_ratio,
            f64::MIN_POSITIVE,
            0.999,
        )?;
        check_range("spot_level", f(self.spot_level), 0.0, 1.0)?;
        Ok(())
    }
}

fn uniform(rng: &mut Pcg64Mcg, (lo, hi): (f64, f64)) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

impl DropletSpec {
    /// Draw droplet `index` of a run seeded with `seed`: shape, diameter, angle, levels, tail,
    /// satellites, optional spot and position, all from one `Pcg64Mcg` seeded with
    /// [`sample_seed`]`(seed, index)`, always consuming the same number of draws in the same order
    /// (so changing one range does not reshuffle the others). When the silhouette is longer
    /// than the image allows, the tail and the gaps between drops are shortened and, if still
    /// needed, trailing satellites dropped. The position keeps the whole silhouette `margin_px`
    /// inside the image when it fits (otherwise it is centred).
    pub fn random(seed: u64, index: u64, cfg: &RandomDropletConfig) -> Result<DropletSpec> {
        cfg.validate()?;
        let mut rng = Pcg64Mcg::seed_from_u64(sample_seed(seed, index));
        let shape = cfg.shapes[rng.random_range(0..cfg.shapes.len())];
        let d_um = uniform(&mut rng, cfg.diameter_um);
        let diameter = d_um * cfg.px_per_um;
        let angle_deg = uniform(&mut rng, cfg.angle_deg);
        let f = |(a, b): (f32, f32)| (a as f64, b as f64);
        let background = uniform(&mut rng, f(cfg.background)) as f32;
        let droplet = uniform(&mut rng, f(cfg.droplet)) as f32;
        let tail_length = uniform(&mut rng, cfg.tail_length);
        let tail_width = uniform(&mut rng, cfg.tail_width);
        let tail_tip_ratio = uniform(&mut rng, cfg.tail_tip_ratio);
        let n_sat = rng.random_range(cfg.satellite_count.0..=cfg.satellite_count.1);
        let mut satellites = Vec::new();
        let mut behind = 0.5 * diameter;
        for i in 0..cfg.satellite_count.1 {
            let ratio = uniform(&mut rng, cfg.satellite_diameter_ratio);
            let gap = uniform(&mut rng, cfg.satellite_gap_ratio);
            let lat = uniform(&mut rng, (-1.0, 1.0)) * cfg.satellite_lateral_ratio;
            if shape == Shape::Satellites && i < n_sat {
                let ds = ratio * diameter;
                behind += gap * diameter + 0.5 * ds;
                satellites.push(Satellite {
                    behind,
                    lateral: lat * diameter,
                    diameter: ds,
                });
                behind += 0.5 * ds;
            }
        }
        let spot_u = rng.random::<f64>();
        let spot_ratio = uniform(&mut rng, cfg.spot_diameter_ratio);
        let spot_level = uniform(&mut rng, f(cfg.spot_level)) as f32;
        let spot = (spot_u < cfg.spot_probability).then_some(BrightSpot {
            diameter_ratio: spot_ratio,
            level: spot_level,
        });
        let pos_u = (rng.random::<f64>(), rng.random::<f64>());
        let mut spec = DropletSpec {
            height: cfg.height,
            width: cfg.width,
            shape,
            diameter,
            cx: 0.0,
            cy: 0.0,
            angle_deg,
            tail_length,
            tail_width,
            tail_tip_ratio,
            satellites,
            background,
            droplet,
            spot,
        };
        // Shorten the tail and the gaps between drops (×0.9 at a time, at most 12 times), then
        // drop trailing satellites, until the silhouette fits inside the margins.
        let fits = |s: &DropletSpec| {
            let (x0, y0, x1, y1) = s.relative_bbox();
            x1 - x0 <= cfg.width as f64 - 1.0 - 2.0 * cfg.margin_px
                && y1 - y0 <= cfg.height as f64 - 1.0 - 2.0 * cfg.margin_px
        };
        let mut shrink = 0;
        while !fits(&spec) {
            if shrink < 12 {
                shrink += 1;
                spec.tail_length *= 0.9;
                let mut prev_end = 0.5 * spec.diameter;
                let mut new_end = prev_end;
                for s in &mut spec.satellites {
                    let gap = s.behind - 0.5 * s.diameter - prev_end;
                    prev_end = s.behind + 0.5 * s.diameter;
                    s.behind = new_end + 0.9 * gap + 0.5 * s.diameter;
                    new_end = s.behind + 0.5 * s.diameter;
                }
            } else if spec.satellites.len() > 1 {
                spec.satellites.pop();
            } else {
                break;
            }
        }
        let (x0, y0, x1, y1) = spec.relative_bbox();
        let place = |u: f64, n: usize, lo_rel: f64, hi_rel: f64| -> f64 {
            let lo = cfg.margin_px - lo_rel;
            let hi = n as f64 - 1.0 - cfg.margin_px - hi_rel;
            if lo <= hi {
                lo + (hi - lo) * u
            } else {
                (n as f64 - 1.0) / 2.0 - 0.5 * (lo_rel + hi_rel)
            }
        };
        spec.cx = place(pos_u.0, cfg.width, x0, x1);
        spec.cy = place(pos_u.1, cfg.height, y0, y1);
        spec.validate()?;
        Ok(spec)
    }
}
