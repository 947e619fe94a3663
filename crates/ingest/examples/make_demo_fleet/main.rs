//! Writes `data/demo-fleet/`, the bundled SYNTHETIC demo fleet that `drivecycle run` uses when
//! given no logs: ten drives along the demo route as ULog, GPX and GPS CSV, made from the
//! study's Kathmandu cycle's micro-trips recombined for each drive's traffic (see `fleet.rs`
//! and `data/README.md`). Seeded: every run writes the same bytes, and
//! `crates/ingest/tests/demo_fleet.rs` checks that the committed files are this output.
//!
//! `cargo run -p drivecycle-ingest --example make_demo_fleet [-- OUT_DIR]`

mod fleet;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/demo-fleet").into());
    std::fs::create_dir_all(&out)?;
    let mut total = 0;
    for (i, (name, bytes)) in fleet::files()?.into_iter().enumerate() {
        let (duration_s, fixes) = fleet::summary(i)?;
        std::fs::write(std::path::Path::new(&out).join(name), &bytes)?;
        println!(
            "{name:<24} {:>8} bytes  {fixes:>5} fixes over {duration_s:>5} s  {}",
            bytes.len(),
            fleet::FLEET[i].traffic
        );
        total += bytes.len();
    }
    println!("{out}: {total} bytes in all");
    Ok(())
}
