//! `cargo xtask camera`: the realism of `dgmn fit`'s camera-adaptive defaults on the fixtures
//! and the photographs, against the paper's naive guess, with the ablations that chose them.

use crate::common::repo;
use anyhow::Context;
use dgmn_experiments::droplets::camera;
use std::path::PathBuf;

/// Arguments of `camera`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Image folders (default: fixtures/droplets and ../shared/droplets).
    #[arg(long, value_delimiter = ',')]
    pub images: Option<Vec<PathBuf>>,
    /// Only the defaults, no ablation variants.
    #[arg(long)]
    pub defaults_only: bool,
    /// Only these variants (comma-separated names; `default` is always run).
    #[arg(long, value_delimiter = ',')]
    pub variants: Option<Vec<String>>,
    /// Results folder.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
}

/// Run `camera`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dirs = args.images.clone().unwrap_or_else(|| {
        vec![
            repo().join("fixtures/droplets"),
            repo().join("../shared/droplets"),
        ]
    });
    let mut variants = camera::variants();
    if args.defaults_only {
        variants.truncate(1);
    }
    if let Some(names) = &args.variants {
        variants.retain(|v| v.name == "default" || names.contains(&v.name));
    }
    let mut images = Vec::new();
    let mut sources = String::new();
    for d in &dirs {
        if !d.is_dir() {
            eprintln!("skipping {}: not a folder", d.display());
            continue;
        }
        let v = camera::list_images(d)?;
        let shown = d
            .canonicalize()
            .ok()
            .and_then(|c| {
                let root = repo().canonicalize().ok()?;
                let parent = root.parent()?.to_path_buf();
                c.strip_prefix(&root)
                    .map(std::path::Path::to_path_buf)
                    .or_else(|_| c.strip_prefix(&parent).map(|p| PathBuf::from("..").join(p)))
                    .ok()
            })
            .unwrap_or_else(|| d.clone());
        sources.push_str(&format!("- `{}`: {} images\n", shown.display(), v.len()));
        if std::fs::read_to_string(d.join("README.md"))
            .unwrap_or_default()
            .contains("InkJetDroplet")
        {
            sources.push_str(&format!(
                "  {}\n",
                dgmn_experiments::droplets::study::REAL_PHOTOS_CITATION
            ));
        }
        images.extend(v);
    }
    anyhow::ensure!(!images.is_empty(), "no images found in {dirs:?}");
    let rows = camera::run(&images, &variants, &mut |l| eprintln!("{l}"))?;
    let dir = args.out.join("droplets");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let md = camera::markdown(&rows, &variants, &sources);
    std::fs::write(dir.join("camera.md"), &md)?;
    std::fs::write(dir.join("camera.csv"), camera::csv(&rows))?;
    println!("{md}");
    println!("wrote {}", dir.join("camera.md").display());
    Ok(())
}
