//! Print the camera record of fit directories:
//! `cargo run --release -p dgmn-camera --example record_of_fit -- FITDIR...`.

fn main() {
    for dir in std::env::args().skip(1) {
        let p = std::path::Path::new(&dir);
        let read = |n: &str| std::fs::read_to_string(p.join(n)).unwrap_or_default();
        let ideal = match dgmn_io::read_gray(p.join("ideal.png")) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        match dgmn_camera::PhotoRecord::from_fit(
            &dir,
            &dir,
            &ideal,
            &read("params.toml"),
            &read("report.json"),
        ) {
            Ok(r) => println!("{}", serde_json::to_string_pretty(&r).unwrap_or_default()),
            Err(e) => eprintln!("{dir}: {e}"),
        }
    }
}
