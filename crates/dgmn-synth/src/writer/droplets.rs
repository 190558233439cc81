//! The droplet PNG dataset (no `layout.toml`): generated scenes in `sharp/` and `degraded/`.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use rayon::prelude::*;

use super::error::Result;
use super::layout::{Buffers, Layout, prepare_dataset};
use super::lock::{self, WriterLock};
use super::merge::{dataset_identity, part_preamble};
use super::{
    Note, Observer, Unit, WriteError, WriteOptions, WriteSummary, check_written, partial,
    remove_stray_shared, role_of, scale, stopped, thread_pool,
};
use crate::manifest::{self, MANIFEST_FILE};
use crate::{DatasetInfo, Generator, Planner};

/// [`super::write`] for generated scenes in PNG folders.
pub(super) fn write(
    options: &WriteOptions,
    stop: &AtomicBool,
    observer: &dyn Observer,
) -> Result<WriteSummary> {
    let out = &options.out;
    let shard = options.shard;
    let png = options.png;
    let planner = Planner::new(options.config.clone())?;
    if let Some(i) = options.index
        && i >= planner.config().count
    {
        return Err(WriteError::IndexOutside {
            index: i,
            count: planner.config().count,
        });
    }
    // Plan one renderer before touching the directory: kernels too large
    // for the image or for memory are refused here, not in the workers.
    Generator::new(&planner)?;
    let pool = thread_pool(options.threads)?;
    let info = DatasetInfo::new(planner.config().clone(), png.bits());
    let layout = Layout {
        root: out.clone(),
        size: planner.config().size,
        bits: png.bits(),
    };
    let role = role_of(shard, options.index);
    let lock = WriterLock::acquire(out, role)?;
    super::warn_unlocked(&lock, out, observer);
    lock::setup(out, role, || {
        remove_stray_shared(out, &lock)?;
        scale::check_default_layout(out)?;
        prepare_dataset(&layout, &info, true)
    })?;
    let identity = dataset_identity(out)?;

    let count = planner.config().count;
    let single = options.index;
    layout.remove_stray_temporaries(role, &lock)?;
    let wanted = match single {
        Some(_) => 1,
        None => shard.len(count),
    };
    let todo: Vec<u64> = match single {
        Some(i) => vec![i],
        None => pool.install(|| {
            let owned: Vec<u64> = shard.indices(count).collect();
            owned
                .par_iter()
                .copied()
                .filter(|&i| !layout.is_complete(i))
                .collect()
        }),
    };
    let skipped = wanted - todo.len() as u64;

    observer.start(todo.len() as u64, Unit::Samples);
    if skipped > 0 {
        observer.note(&Note::Resuming { skipped, wanted });
    }
    let t0 = Instant::now();
    let outcome = pool.install(|| {
        crate::run_samples(
            &planner,
            &todo,
            stop,
            Buffers::default,
            |buf, plan, sharp, degraded| -> Result<()> {
                buf.write(&layout, plan.index, sharp, degraded, png)?;
                observer.advance();
                Ok(())
            },
        )
    });
    observer.finish();
    let elapsed = t0.elapsed().as_secs_f64();
    let report = match outcome {
        Ok(r) => r,
        Err(f) => {
            return Err(partial(
                f.error,
                format!(
                    "{} new samples were finished and are kept ({skipped} were already complete)",
                    f.written
                ),
            ));
        }
    };
    let done = report.written;
    if report.stopped {
        return Err(stopped(
            done,
            skipped + done,
            wanted,
            format!(
                "{done} new samples written in this run ({} of {wanted} complete, {} to go); \
                 rerun the same command to resume (complete samples are kept)",
                skipped + done,
                wanted - skipped - done
            ),
        ));
    }
    let mut summary = WriteSummary {
        samples: wanted,
        written: done,
        skipped,
        unit: Unit::Samples,
        elapsed,
        threads: pool.current_num_threads(),
        manifest: None,
        row: None,
        files: Vec::new(),
    };

    if let Some(i) = single {
        let files = vec![layout.sharp(i), layout.degraded(i)];
        check_written(out, files.clone())?;
        let plan = planner.plan(i)?;
        summary.row = Some((planner.manifest_header(), planner.manifest_row(&plan)));
        summary.files = files;
        return Ok(summary);
    }

    let manifest_path = if shard.is_whole() {
        out.join(MANIFEST_FILE)
    } else {
        out.join(manifest::part_file_name(shard))
    };
    // Streamed: a large dataset's manifest is not built in memory.
    let mut file = dgmn_io::AtomicFile::create(&manifest_path)?;
    let mut text = part_preamble(shard, &identity);
    text.push_str(&planner.manifest_header());
    text.push('\n');
    for i in shard.indices(count) {
        text.push_str(&planner.manifest_row(&planner.plan(i)?));
        text.push('\n');
        if text.len() > 1 << 20 {
            file.write_all(text.as_bytes())?;
            text.clear();
        }
    }
    file.write_all(text.as_bytes())?;
    file.commit()?;
    check_written(
        out,
        [out.join("dataset.toml"), manifest_path.clone()]
            .into_iter()
            .chain(
                shard
                    .indices(count)
                    .flat_map(|i| [layout.sharp(i), layout.degraded(i)]),
            ),
    )?;
    summary.manifest = Some(manifest_path);
    Ok(summary)
}
