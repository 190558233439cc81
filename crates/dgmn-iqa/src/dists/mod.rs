//! DISTS (Ding, Ma, Wang, Simoncelli 2020) in Rust, mirroring the `DISTS_pytorch` reference.
//!
//! **Network** (`DISTS_pytorch/DISTS_pt.py`, default `forward(x, y)` path: no gradients, no batch
//! averaging, and no resizing — the reference's `prepare_image(resize=False)` default leaves the
//! image as it is): the input is normalised with the ImageNet mean `[0.485, 0.456, 0.406]` and
//! std `[0.229, 0.224, 0.225]` and run through torchvision's VGG16 `features` up to `relu5_3`
//! (3×3 convolutions, padding 1, each followed by ReLU), with every max-pooling replaced by
//! L2-pooling: the squared input filtered with the normalised 3×3 Hann window
//! `[0.5, 1, 0.5]ᵀ[0.5, 1, 0.5]/4`, stride 2, zero padding 1, then `sqrt(· + 1e-12)`. The six
//! stages compared are the **un-normalised** input (3 channels) and relu1_2 (64), relu2_2 (128),
//! relu3_3 (256), relu4_3 (512), relu5_3 (512): 1475 channels. Grayscale images are repeated over
//! the three input channels.
//!
//! **Score.** Per channel, with global spatial means μ, variances σ² and covariance σxy of the two
//! feature maps, the structure term `S1 = (2μxμy + c1)/(μx² + μy² + c1)` and texture term
//! `S2 = (2σxy + c2)/(σx² + σy² + c2)`, c1 = c2 = 1e-6; `DISTS = 1 − Σ (α·S1 + β·S2)` with α and β
//! divided by their joint sum `Σα + Σβ`. Lower is better; 0 for identical images.
//!
//! **Weights file** (safetensors, all `F32`), written by `tools/export_dists_weights.py` from
//! torchvision's VGG16 `IMAGENET1K_V1` and `DISTS_pytorch`'s `weights.pt`:
//!
//! | tensor | shape |
//! | --- | --- |
//! | `features.{i}.weight`, i ∈ {0, 2, 5, 7, 10, 12, 14, 17, 19, 21, 24, 26, 28} | `[out, in, 3, 3]` |
//! | `features.{i}.bias` | `[out]` |
//! | `alpha`, `beta` | `[1475]` (or `[1, 1475, 1, 1]` as in `weights.pt`) |
//!
//! (`features.{i}` are torchvision's module indices in `vgg16().features`.)
//!
//! **Speed.** The 3×3 convolutions after the first run as Winograd F(4×4, 3×3) (`winograd.rs`;
//! the first, and [`ConvPath::Im2col`], as im2col over bands of output rows); every GEMM is a
//! single-threaded `faer` product, and the GEMMs of a layer run as column blocks side by side on
//! rayon (`gemm.rs`), as do the tile transforms, bias/ReLU, pooling and the statistics. A batch of
//! candidates runs as one tall image, so each layer's GEMMs cover all candidates. The prepared
//! form caches the reference's features and statistics, so a candidate costs one forward pass.
//! Feature statistics are accumulated in `f64`.

mod gemm;
mod net;
mod winograd;

use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use ndarray::Array2;
use rayon::prelude::*;
use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use net::{Net, Workspace};

use crate::{IqaError, Metric, PreparedMetric, check_candidate, check_image, check_pair};

/// torchvision `vgg16().features` indices of the 13 convolutions, with (in, out) channels.
pub const VGG16_CONVS: [(usize, usize, usize); 13] = [
    (0, 3, 64),
    (2, 64, 64),
    (5, 64, 128),
    (7, 128, 128),
    (10, 128, 256),
    (12, 256, 256),
    (14, 256, 256),
    (17, 256, 512),
    (19, 512, 512),
    (21, 512, 512),
    (24, 512, 512),
    (26, 512, 512),
    (28, 512, 512),
];
/// Convolutions per stage (stages 1..5).
const STAGE_CONVS: [usize; 5] = [2, 2, 3, 3, 3];
/// Channels of the six compared stages.
pub const STAGE_CHANNELS: [usize; 6] = [3, 64, 128, 256, 512, 512];
/// Total channels (length of alpha and beta).
pub const N_CHANNELS: usize = 1475;
/// ImageNet mean used by DISTS.
pub const MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet std used by DISTS.
pub const STD: [f32; 3] = [0.229, 0.224, 0.225];
/// Structure-term constant.
pub const C1: f64 = 1e-6;
/// Texture-term constant.
pub const C2: f64 = 1e-6;

/// How the 3×3 convolutions are computed. All give the same network to f32 rounding (the paths
/// agree to ≈ 1e-7 in the distance, and all stay within 1e-6 of the DISTS_pytorch goldens).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConvPath {
    /// Winograd F(4×4, 3×3) (the default): per layer 36 GEMMs of the transformed filters
    /// (`cout × cin`, computed once per weights and cached) by the transformed 6×6 input tiles,
    /// 4× fewer multiply-adds than im2col. Its larger transform coefficients give features
    /// ≈ 2–5e-6 of the largest feature from im2col's, against ≈ 1e-6 for F(2×2, 3×3) (unit test
    /// `winograd_features_match_im2col_features`); in the distance both stay within ≈ 1e-7 of
    /// im2col (`tests/dists_paths.rs`). The first convolution (3 input channels) stays on im2col.
    #[default]
    Winograd4,
    /// Winograd F(2×2, 3×3): 16 GEMMs per layer by the transformed 4×4 input tiles, 2.25× fewer
    /// multiply-adds than im2col; its transforms only add, subtract and halve.
    Winograd,
    /// im2col + one GEMM per band of output rows: the direct convolution, kept as the reference.
    Im2col,
}

/// One 3×3 convolution: weights `[out, in·9]` (row-major `[out][in][ky][kx]`) and biases.
#[derive(Debug, Clone)]
struct Conv {
    cin: usize,
    cout: usize,
    w: Array2<f32>,
    b: Vec<f32>,
    /// F(2×2, 3×3)-transformed filters `[16][out][in]`, made on first use.
    wino2: OnceLock<Vec<f32>>,
    /// F(4×4, 3×3)-transformed filters `[36][out][in]`, made on first use.
    wino4: OnceLock<Vec<f32>>,
}

/// The DISTS parameters: 13 VGG16 convolutions and the 1475 alpha and beta weights.
#[derive(Debug, Clone)]
pub struct DistsWeights {
    convs: Vec<Conv>,
    alpha: Vec<f32>,
    beta: Vec<f32>,
}

fn weights_err(source: &str, reason: impl Into<String>) -> IqaError {
    IqaError::Weights {
        source_name: source.to_string(),
        reason: reason.into(),
    }
}

fn read_f32(
    st: &SafeTensors<'_>,
    name: &str,
    shapes: &[&[usize]],
    source: &str,
) -> Result<Vec<f32>, IqaError> {
    let t = st
        .tensor(name)
        .map_err(|_| weights_err(source, format!("tensor {name:?} is missing")))?;
    if t.dtype() != Dtype::F32 {
        return Err(weights_err(
            source,
            format!("tensor {name:?} has dtype {:?}, expected F32", t.dtype()),
        ));
    }
    if !shapes.contains(&t.shape()) {
        return Err(weights_err(
            source,
            format!(
                "tensor {name:?} has shape {:?}, expected {:?}",
                t.shape(),
                shapes[0]
            ),
        ));
    }
    Ok(t.data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

impl DistsWeights {
    /// Builds the weights from raw tensors: `convs[k] = (weight [out·in·9], bias [out])` in the order
    /// of [`VGG16_CONVS`], and alpha, beta of length 1475. Errors name the wrong tensor.
    pub fn new(
        convs: Vec<(Vec<f32>, Vec<f32>)>,
        alpha: Vec<f32>,
        beta: Vec<f32>,
    ) -> Result<Self, IqaError> {
        let src = "<tensors>";
        if convs.len() != VGG16_CONVS.len() {
            return Err(weights_err(
                src,
                format!("{} convolutions given, expected 13", convs.len()),
            ));
        }
        let mut out = Vec::with_capacity(13);
        for ((w, b), &(idx, cin, cout)) in convs.into_iter().zip(&VGG16_CONVS) {
            if w.len() != cout * cin * 9 || b.len() != cout {
                return Err(weights_err(
                    src,
                    format!(
                        "features.{idx}: weight {} / bias {} values, expected {} / {cout}",
                        w.len(),
                        b.len(),
                        cout * cin * 9
                    ),
                ));
            }
            out.push(Conv {
                cin,
                cout,
                w: Array2::from_shape_vec((cout, cin * 9), w).expect("checked length"),
                b,
                wino2: OnceLock::new(),
                wino4: OnceLock::new(),
            });
        }
        if alpha.len() != N_CHANNELS || beta.len() != N_CHANNELS {
            return Err(weights_err(src, "alpha and beta need 1475 values each"));
        }
        let all = out
            .iter()
            .flat_map(|c| c.w.iter().chain(&c.b))
            .chain(&alpha)
            .chain(&beta);
        if let Some(v) = all.into_iter().find(|v| !v.is_finite()) {
            return Err(weights_err(src, format!("non-finite weight {v}")));
        }
        let sum: f64 = alpha.iter().chain(&beta).map(|&v| v as f64).sum();
        if sum == 0.0 {
            return Err(weights_err(src, "alpha and beta sum to zero"));
        }
        Ok(Self {
            convs: out,
            alpha,
            beta,
        })
    }

    /// Reads the safetensors layout documented in the module docs.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, IqaError> {
        Self::from_safetensors_named(bytes, "<bytes>")
    }

    fn from_safetensors_named(bytes: &[u8], source: &str) -> Result<Self, IqaError> {
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| weights_err(source, format!("not a valid safetensors file ({e})")))?;
        let mut convs = Vec::with_capacity(13);
        for &(idx, cin, cout) in &VGG16_CONVS {
            let w = read_f32(
                &st,
                &format!("features.{idx}.weight"),
                &[&[cout, cin, 3, 3]],
                source,
            )?;
            let b = read_f32(&st, &format!("features.{idx}.bias"), &[&[cout]], source)?;
            convs.push((w, b));
        }
        let ab_shapes: [&[usize]; 2] = [&[N_CHANNELS], &[1, N_CHANNELS, 1, 1]];
        let alpha = read_f32(&st, "alpha", &ab_shapes, source)?;
        let beta = read_f32(&st, "beta", &ab_shapes, source)?;
        Self::new(convs, alpha, beta).map_err(|e| match e {
            IqaError::Weights { reason, .. } => weights_err(source, reason),
            other => other,
        })
    }

    /// Serialises to the safetensors layout that [`DistsWeights::from_safetensors`] reads.
    pub fn to_safetensors(&self) -> Vec<u8> {
        let mut named: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        let bytes =
            |v: &mut dyn Iterator<Item = f32>| v.flat_map(f32::to_le_bytes).collect::<Vec<u8>>();
        for (c, &(idx, cin, cout)) in self.convs.iter().zip(&VGG16_CONVS) {
            named.push((
                format!("features.{idx}.weight"),
                vec![cout, cin, 3, 3],
                bytes(&mut c.w.iter().copied()),
            ));
            named.push((
                format!("features.{idx}.bias"),
                vec![cout],
                bytes(&mut c.b.iter().copied()),
            ));
        }
        named.push((
            "alpha".into(),
            vec![N_CHANNELS],
            bytes(&mut self.alpha.iter().copied()),
        ));
        named.push((
            "beta".into(),
            vec![N_CHANNELS],
            bytes(&mut self.beta.iter().copied()),
        ));
        let views: Vec<(String, TensorView<'_>)> = named
            .iter()
            .map(|(n, s, d)| {
                (
                    n.clone(),
                    TensorView::new(Dtype::F32, s.clone(), d).expect("consistent sizes"),
                )
            })
            .collect();
        safetensors::serialize(views, None).expect("serialising in-memory tensors")
    }

    /// Deterministic, **non-pretrained** weights of the right shapes, given by a closed-form formula
    /// (the one of `tools/iqa_goldens.py`, reproduced bit for bit): with
    /// `u(i, salt) = h/2³² − 0.5`, `h = mix((i + salt)·2654435761 mod 2³²)`,
    /// `mix(h) = ((h ⊕ (h ≫ 15))·2246822519) mod 2³²`, conv `k` has weights
    /// `f32(u(i, 1000003·(2k+1))·√(24/fan_in))` and biases `f32(0.02·u(i, 1000003·(2k+2)))`;
    /// alpha = `f32(0.1 + 0.05·u(i, 77777))`, beta = `f32(0.1 + 0.05·u(i, 88888))`.
    /// For goldens and benchmarks only: this is not a perceptual metric.
    pub fn closed_form() -> Self {
        let u = |i: u64, salt: u64| {
            let h = ((i + salt) * 2_654_435_761) % (1 << 32);
            let h = ((h ^ (h >> 15)) * 2_246_822_519) % (1 << 32);
            h as f64 / 4_294_967_296.0 - 0.5
        };
        let convs = VGG16_CONVS
            .iter()
            .enumerate()
            .map(|(k, &(_, cin, cout))| {
                let k = k as u64;
                let scale = (24.0 / (cin * 9) as f64).sqrt();
                let w = (0..(cout * cin * 9) as u64)
                    .map(|i| (u(i, 1_000_003 * (2 * k + 1)) * scale) as f32)
                    .collect();
                let b = (0..cout as u64)
                    .map(|i| (0.02 * u(i, 1_000_003 * (2 * k + 2))) as f32)
                    .collect();
                (w, b)
            })
            .collect();
        let ab = |salt| {
            (0..N_CHANNELS as u64)
                .map(|i| (0.1 + 0.05 * u(i, salt)) as f32)
                .collect()
        };
        Self::new(convs, ab(77_777), ab(88_888)).expect("closed-form weights have the right shapes")
    }
}

/// The DISTS metric ([`Metric`] name `dists`).
#[derive(Debug, Clone)]
pub struct Dists {
    weights: Arc<DistsWeights>,
    path: ConvPath,
}

impl Dists {
    /// DISTS with the given weights.
    pub fn new(weights: DistsWeights) -> Self {
        Self {
            weights: Arc::new(weights),
            path: ConvPath::default(),
        }
    }

    /// The same metric computing its convolutions by `path` (the weights are shared).
    pub fn with_conv_path(mut self, path: ConvPath) -> Self {
        self.path = path;
        self
    }

    /// How this metric computes its convolutions.
    pub fn conv_path(&self) -> ConvPath {
        self.path
    }

    /// DISTS from the bytes of a safetensors weights file (layout in the module docs).
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, IqaError> {
        Ok(Self::new(DistsWeights::from_safetensors(bytes)?))
    }

    /// DISTS from a safetensors weights file written by `tools/export_dists_weights.py`.
    pub fn load(path: &Path) -> Result<Self, IqaError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path)
            .map_err(|e| weights_err(&name, format!("cannot read the file ({e})")))?;
        Ok(Self::new(DistsWeights::from_safetensors_named(
            &bytes, &name,
        )?))
    }

    /// DISTS distance of two images (0 = identical, lower is better).
    pub fn distance(&self, a: &Array2<f32>, b: &Array2<f32>) -> Result<f64, IqaError> {
        check_pair(a, b)?;
        self.prepare_dists(a)?.distance(b)
    }

    /// Prepares a reference (its features and their statistics are cached).
    pub fn prepare_dists(&self, reference: &Array2<f32>) -> Result<PreparedDists, IqaError> {
        check_image(reference, "reference")?;
        let (rows, cols) = reference.dim();
        let net = Net {
            w: &self.weights,
            path: self.path,
        };
        let mut ws = Workspace::default();
        let img = reference.as_standard_layout();
        let x = img.as_slice().expect("standard");
        let mut feats = Vec::with_capacity(5);
        let mut stats = vec![channel_stats(x, None)];
        net.forward(x, 1, rows, cols, &mut ws, |_, f, c, _| {
            let hw = f.len() / c;
            stats.extend(
                f.par_chunks(hw)
                    .map(|ch| channel_stats(ch, None))
                    .collect::<Vec<_>>(),
            );
            feats.push(f.to_vec());
        });
        Ok(PreparedDists {
            weights: self.weights.clone(),
            path: self.path,
            rows,
            cols,
            image: x.to_vec(),
            feats,
            stats,
            pool: Mutex::new(vec![ws]),
        })
    }
}

impl Metric for Dists {
    fn name(&self) -> &str {
        "dists"
    }
    fn prepare(&self, reference: &Array2<f32>) -> Result<Box<dyn PreparedMetric>, IqaError> {
        Ok(Box::new(self.prepare_dists(reference)?))
    }
}

/// Per-channel sums: `(Σx, Σx², Σx·y, n)`.
#[derive(Debug, Clone, Copy)]
struct Stats {
    s: f64,
    ss: f64,
    sxy: f64,
    n: f64,
}

fn channel_stats(y: &[f32], x: Option<&[f32]>) -> Stats {
    let mut s = [0f64; 4];
    let mut ss = [0f64; 4];
    let mut sxy = [0f64; 4];
    let yc = y.chunks_exact(4);
    let yr = yc.remainder();
    match x {
        Some(x) => {
            let xc = x.chunks_exact(4);
            let xr = xc.remainder();
            for (a, b) in yc.zip(xc) {
                for l in 0..4 {
                    let (a, b) = (a[l] as f64, b[l] as f64);
                    s[l] += a;
                    ss[l] += a * a;
                    sxy[l] += a * b;
                }
            }
            for (l, (&a, &b)) in yr.iter().zip(xr).enumerate() {
                let (a, b) = (a as f64, b as f64);
                s[l] += a;
                ss[l] += a * a;
                sxy[l] += a * b;
            }
        }
        None => {
            for a in yc {
                for l in 0..4 {
                    let a = a[l] as f64;
                    s[l] += a;
                    ss[l] += a * a;
                }
            }
            for (l, &a) in yr.iter().enumerate() {
                let a = a as f64;
                s[l] += a;
                ss[l] += a * a;
            }
            sxy = ss;
        }
    }
    Stats {
        s: s.iter().sum(),
        ss: ss.iter().sum(),
        sxy: sxy.iter().sum(),
        n: y.len() as f64,
    }
}

/// DISTS with a prepared reference: the reference's features (all six stages) and their
/// statistics are cached; a candidate costs one VGG16 forward pass.
pub struct PreparedDists {
    weights: Arc<DistsWeights>,
    path: ConvPath,
    rows: usize,
    cols: usize,
    image: Vec<f32>,
    feats: Vec<Vec<f32>>,
    /// Reference statistics per channel of stage 0 (one entry: the three input channels are the
    /// same image) then stages 1..5.
    stats: Vec<Stats>,
    pool: Mutex<Vec<Workspace>>,
}

impl std::fmt::Debug for PreparedDists {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedDists")
            .field("rows", &self.rows)
            .field("cols", &self.cols)
            .finish_non_exhaustive()
    }
}

fn terms(x: &Stats, y: &Stats) -> (f64, f64) {
    let n = x.n;
    let (mx, my) = (x.s / n, y.s / n);
    let vx = x.ss / n - mx * mx;
    let vy = y.ss / n - my * my;
    let cov = y.sxy / n - mx * my;
    let s1 = (2.0 * mx * my + C1) / (mx * mx + my * my + C1);
    let s2 = (2.0 * cov + C2) / (vx + vy + C2);
    (s1, s2)
}

/// Candidates per batched forward pass of [`PreparedDists::distance_many`] (bounds the memory:
/// about 30 MB of activations per 230×230 candidate).
pub const MAX_BATCH: usize = 16;

impl PreparedDists {
    fn workspace(&self) -> Workspace {
        // A workspace from the pool (not thread-local: rayon may run another distance() on this
        // thread while this one waits inside a parallel section).
        self.pool
            .lock()
            .map(|mut p| p.pop())
            .ok()
            .flatten()
            .unwrap_or_default()
    }

    fn give_back(&self, ws: Workspace) {
        if let Ok(mut p) = self.pool.lock() {
            p.push(ws);
        }
    }

    /// `1 − Σ (α·S1 + β·S2)` from a candidate's channel statistics (stage 0 first).
    fn score(&self, cand_stats: &[Stats]) -> f64 {
        let wsum: f64 = self
            .weights
            .alpha
            .iter()
            .chain(&self.weights.beta)
            .map(|&v| v as f64)
            .sum();
        let (alpha, beta) = (&self.weights.alpha, &self.weights.beta);
        let mut sim = 0.0f64;
        // Stage 0: the three identical input channels.
        let (s1, s2) = terms(&self.stats[0], &cand_stats[0]);
        for c in 0..3 {
            sim += alpha[c] as f64 / wsum * s1 + beta[c] as f64 / wsum * s2;
        }
        for (i, (x, yv)) in self.stats[1..].iter().zip(&cand_stats[1..]).enumerate() {
            let (s1, s2) = terms(x, yv);
            sim += alpha[3 + i] as f64 / wsum * s1 + beta[3 + i] as f64 / wsum * s2;
        }
        1.0 - sim
    }

    /// Distances of many candidates, in batched forward passes of up to [`MAX_BATCH`] images
    /// (one im2col and one GEMM per layer and band over the whole batch). Each result equals
    /// [`PreparedMetric::distance`] of that candidate; a candidate of the wrong size or with a
    /// non-finite pixel gets its own error and does not affect the others.
    pub fn distance_many(&self, candidates: &[&Array2<f32>]) -> Vec<Result<f64, IqaError>> {
        let mut out: Vec<Result<f64, IqaError>> = candidates
            .iter()
            .map(|c| check_candidate((self.rows, self.cols), c).map(|()| f64::NAN))
            .collect();
        let valid: Vec<usize> = (0..candidates.len()).filter(|&i| out[i].is_ok()).collect();
        let hw0 = self.rows * self.cols;
        let mut ws = self.workspace();
        let mut x = Vec::new();
        for chunk in valid.chunks(MAX_BATCH) {
            let bsz = chunk.len();
            x.clear();
            for &i in chunk {
                x.extend(candidates[i].iter().copied());
            }
            let mut per: Vec<Vec<Stats>> = chunk
                .iter()
                .enumerate()
                .map(|(j, _)| {
                    let mut v = Vec::with_capacity(N_CHANNELS - 2);
                    v.push(channel_stats(&x[j * hw0..(j + 1) * hw0], Some(&self.image)));
                    v
                })
                .collect();
            let net = Net {
                w: &self.weights,
                path: self.path,
            };
            net.forward(&x, bsz, self.rows, self.cols, &mut ws, |stage, f, c, _| {
                let hw = f.len() / (c * bsz);
                let r = &self.feats[stage - 1];
                // Feature maps in [c][batch] order; the reference has [c].
                let stats: Vec<Stats> = f
                    .par_chunks(hw)
                    .enumerate()
                    .map(|(k, yc)| {
                        let ci = k / bsz;
                        channel_stats(yc, Some(&r[ci * hw..(ci + 1) * hw]))
                    })
                    .collect();
                for (k, st) in stats.into_iter().enumerate() {
                    per[k % bsz].push(st);
                }
            });
            for (&i, st) in chunk.iter().zip(&per) {
                out[i] = Ok(self.score(st));
            }
        }
        self.give_back(ws);
        out
    }
}

impl PreparedMetric for PreparedDists {
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, IqaError> {
        check_candidate((self.rows, self.cols), candidate)?;
        let cand = candidate.as_standard_layout();
        let y = cand.as_slice().expect("standard");
        let mut ws = self.workspace();
        let mut cand_stats = Vec::with_capacity(N_CHANNELS - 2);
        cand_stats.push(channel_stats(y, Some(&self.image)));
        let net = Net {
            w: &self.weights,
            path: self.path,
        };
        net.forward(y, 1, self.rows, self.cols, &mut ws, |stage, f, c, _| {
            let hw = f.len() / c;
            let r = &self.feats[stage - 1];
            cand_stats.par_extend(
                f.par_chunks(hw)
                    .zip(r.par_chunks(hw))
                    .map(|(yc, xc)| channel_stats(yc, Some(xc))),
            );
        });
        self.give_back(ws);
        Ok(self.score(&cand_stats))
    }

    fn distance_batch(&self, candidates: &[&Array2<f32>]) -> Vec<Result<f64, IqaError>> {
        self.distance_many(candidates)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_images_and_identity() {
        let d = Dists::new(DistsWeights::closed_form());
        for (r, c) in [(1, 1), (2, 3), (5, 4), (17, 9)] {
            let a = Array2::from_shape_fn((r, c), |(i, j)| ((i * 5 + j * 3) % 7) as f32 / 7.0);
            let b = a.mapv(|v| 1.0 - v);
            let same = d.distance(&a, &a).unwrap();
            assert!(same.abs() < 1e-12, "{r}x{c}: {same}");
            let diff = d.distance(&a, &b).unwrap();
            assert!(diff.is_finite() && diff > 0.0, "{r}x{c}: {diff}");
        }
    }

    #[test]
    fn batched_distances_equal_single_ones() {
        let d = Dists::new(DistsWeights::closed_form());
        let img = |k: usize| {
            Array2::from_shape_fn((19, 23), |(i, j)| {
                ((i * (5 + k) + j * 3) % 11) as f32 / 11.0
            })
        };
        let p = d.prepare_dists(&img(0)).unwrap();
        let cands: Vec<Array2<f32>> = (0..MAX_BATCH + 3).map(img).collect();
        let wrong = Array2::<f32>::zeros((19, 22));
        let mut refs: Vec<&Array2<f32>> = cands.iter().collect();
        refs.insert(4, &wrong);
        let got = p.distance_many(&refs);
        assert_eq!(got.len(), cands.len() + 1);
        assert!(
            got[4].is_err(),
            "the wrong-size candidate has its own error"
        );
        let got: Vec<f64> = got
            .into_iter()
            .enumerate()
            .filter(|(i, _)| *i != 4)
            .map(|(_, r)| r.unwrap())
            .collect();
        for (c, g) in cands.iter().zip(&got) {
            let single = p.distance(c).unwrap();
            assert!((single - g).abs() <= 1e-9, "{single} vs {g}");
        }
        assert!(got[0].abs() < 1e-12 && got[1] > 0.0);
    }

    /// Feature maps of the two convolution paths, stage by stage: the largest difference
    /// relative to the stage's largest feature.
    #[test]
    fn winograd_features_match_im2col_features() {
        let w = DistsWeights::closed_form();
        let (rows, cols) = (47, 53);
        let img: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 7919 % 1009) as f32 / 1009.0) * 0.6 + 0.2)
            .collect();
        let run = |path| {
            let mut feats = Vec::new();
            let net = Net { w: &w, path };
            net.forward(
                &img,
                1,
                rows,
                cols,
                &mut Workspace::default(),
                |_, f, _, _| feats.push(f.to_vec()),
            );
            feats
        };
        let b = run(ConvPath::Im2col);
        for path in [ConvPath::Winograd, ConvPath::Winograd4] {
            let a = run(path);
            for (stage, (fa, fb)) in a.iter().zip(&b).enumerate() {
                let scale = fb.iter().fold(0f32, |m, v| m.max(v.abs()));
                let diff = fa
                    .iter()
                    .zip(fb)
                    .fold(0f32, |m, (x, y)| m.max((x - y).abs()));
                eprintln!(
                    "{path:?} stage {}: max |Δ| / max |f| = {:e}",
                    stage + 1,
                    diff / scale
                );
                assert!(
                    scale > 0.0 && diff <= 1e-5 * scale,
                    "{path:?} stage {}: {diff} of {scale}",
                    stage + 1
                );
            }
        }
    }

    #[test]
    fn round_trip_and_shape_errors() {
        let w = DistsWeights::closed_form();
        let bytes = w.to_safetensors();
        let back = DistsWeights::from_safetensors(&bytes).unwrap();
        assert_eq!(back.alpha, w.alpha);
        assert_eq!(back.convs[12].w, w.convs[12].w);
        let mut convs: Vec<(Vec<f32>, Vec<f32>)> = w
            .convs
            .iter()
            .map(|c| (c.w.iter().copied().collect(), c.b.clone()))
            .collect();
        convs[3].1.pop();
        let err = DistsWeights::new(convs, w.alpha.clone(), w.beta.clone()).unwrap_err();
        assert!(err.to_string().contains("features.7"), "{err}");
    }
}
