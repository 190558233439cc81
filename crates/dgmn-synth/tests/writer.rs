//! The dataset writer on a small dataset: a whole run, a resume that keeps every sample, a
//! stop, shards joined by `merge` into the whole run's manifest, tar shards.

use std::fs;
use std::sync::atomic::AtomicBool;

use dgmn_degrade::DgmnParams;
use dgmn_droplet::RandomDropletConfig;
use dgmn_synth::writer::{Format, Silent, Unit};
use dgmn_synth::{Centre, Shard, SynthConfig, WriteError, WriteOptions, merge, write};

fn config() -> SynthConfig {
    let mut c = SynthConfig::new(vec![Centre::new("a", DgmnParams::default())]);
    c.size = 48;
    c.count = 5;
    c.seed = 3;
    c.droplet = RandomDropletConfig {
        px_per_um: 1.0,
        ..RandomDropletConfig::default()
    };
    c
}

#[test]
fn writes_resumes_stops_shards_and_merges() {
    let dir = tempfile::tempdir().unwrap();
    let go = AtomicBool::new(false);
    let whole = dir.path().join("whole");
    let opts = WriteOptions::new(&whole, config());
    let s = write(&opts, &go, &Silent).unwrap();
    assert_eq!((s.samples, s.written, s.skipped), (5, 5, 0));
    assert_eq!(s.unit, Unit::Samples);
    let manifest = fs::read_to_string(whole.join("manifest.csv")).unwrap();
    assert_eq!(manifest.lines().count(), 6);
    let again = write(&opts, &go, &Silent).unwrap();
    assert_eq!((again.written, again.skipped), (0, 5));

    // A raised stop flag writes nothing and says so.
    let stopped = dir.path().join("stopped");
    let e = write(
        &WriteOptions::new(&stopped, config()),
        &AtomicBool::new(true),
        &Silent,
    )
    .unwrap_err();
    assert!(matches!(e, WriteError::Stopped(_)), "{e}");
    assert!(e.to_string().contains("rerun the same command"), "{e}");

    // Two shards, merged: the whole run's manifest.
    let sharded = dir.path().join("sharded");
    for k in 1..=2 {
        let mut o = WriteOptions::new(&sharded, config());
        o.shard = Shard::new(k, 2).unwrap();
        write(&o, &go, &Silent).unwrap();
    }
    let m = merge(&sharded, &Silent).unwrap();
    assert_eq!((m.parts, m.count), (2, 5));
    assert_eq!(fs::read_to_string(m.manifest).unwrap(), manifest);
    for i in 0..5 {
        let name = format!("{i:06}.png");
        for sub in ["sharp", "degraded"] {
            assert_eq!(
                fs::read(whole.join(sub).join(&name)).unwrap(),
                fs::read(sharded.join(sub).join(&name)).unwrap()
            );
        }
    }

    // Another layout in the same directory is refused, naming layout.toml's absence.
    let mut wds = WriteOptions::new(&whole, config());
    wds.format = Format::WebDataset { shard_size: 2 };
    let e = write(&wds, &go, &Silent).unwrap_err();
    assert!(e.to_string().contains("droplet PNG dataset"), "{e}");

    // Tar shards: three of them, kept on a rerun.
    wds.out = dir.path().join("wds");
    let s = write(&wds, &go, &Silent).unwrap();
    assert_eq!((s.unit, s.written, s.skipped), (Unit::TarShards, 3, 0));
    let s = write(&wds, &go, &Silent).unwrap();
    assert_eq!((s.written, s.skipped), (0, 3));

    // One sample again: its row, no manifest.
    let mut one = WriteOptions::new(&whole, config());
    one.index = Some(2);
    let s = write(&one, &go, &Silent).unwrap();
    assert!(s.manifest.is_none());
    let (_, row) = s.row.unwrap();
    assert!(manifest.contains(&row));
    one.index = Some(5);
    assert!(matches!(
        write(&one, &go, &Silent),
        Err(WriteError::IndexOutside { index: 5, count: 5 })
    ));
}
