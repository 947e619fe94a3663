//! `drivecycle ulog table`: fields of several topics of a ULog on one time base, one table
//! instead of one CSV per topic. The table is `drivecycle_ulog::table`; this command checks
//! the flags, writes the CSV or Parquet and the `.columns.json` sidecar.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::Args;
use drivecycle_pipeline::ulog_table::{
    parquet_bytes, sample, sidecar_path, write_csv, Sampled, TableFormat, TableOptions, Written,
};
use drivecycle_ulog::TopicFilter;

#[derive(Args)]
pub struct TableArgs {
    /// The .ulg file.
    file: PathBuf,
    #[command(flatten)]
    table: TableOptions,
    /// Output: `.csv`, `.parquet`, or `-` for CSV on stdout. The columns' methods and max ages
    /// go to `<OUT stem>.columns.json` beside it (to stderr for `-`).
    #[arg(short = 'o', long, value_name = "OUT")]
    output: PathBuf,
    /// Output format (default: parquet when OUT ends in `.parquet`, else csv).
    #[arg(long, value_enum)]
    format: Option<TableFormat>,
}

pub fn run(a: &TableArgs, json: bool) -> anyhow::Result<()> {
    let specs = a.table.specs()?;
    let parquet = TableFormat::for_output(a.format, &a.output) == TableFormat::Parquet;
    let stdout = crate::output::is_stdout(&a.output);
    if parquet && stdout {
        bail!("Parquet does not go to stdout; name a .parquet file");
    }
    let sidecar_path =
        (!stdout && !crate::output::is_stream(&a.output)).then(|| sidecar_path(&a.output));
    crate::output::guard(
        [a.file.as_path()],
        std::iter::once(a.output.as_path()).chain(sidecar_path.as_deref()),
    )?;
    let data = super::ulog::read(&a.file)?;
    let origin = a.file.display().to_string();
    let topics = TopicFilter::only(specs.iter().map(|s| s.topic.clone()));
    let u = super::ulog::parse(&data, &a.file, topics)?;
    let mut t = sample(&data, &u, &origin, &specs, &a.table)?;
    for w in &t.warnings {
        crate::term::note(w);
    }
    write_outputs(a, parquet, &mut t, sidecar_path.as_deref())?;
    if sidecar_path.is_none() && crate::term::level() > crate::term::Level::Quiet {
        std::io::stderr()
            .lock()
            .write_all(t.sidecar.methods_text().as_bytes())?;
    }
    super::ulog::warn_each(&a.file, &u.damage.summary_lines());
    if json && !stdout {
        crate::output::print_json(&Written {
            output: a.output.display().to_string(),
            columns_json: sidecar_path.as_ref().map(|p| p.display().to_string()),
            table: &t.sidecar,
        })?;
    }
    Ok(())
}

/// The table and its sidecar, both or neither.
fn write_outputs(
    a: &TableArgs,
    parquet: bool,
    t: &mut Sampled<'_, '_>,
    sidecar_path: Option<&Path>,
) -> anyhow::Result<()> {
    let (cols, grid) = (&mut t.columns, &t.grid);
    if !parquet && sidecar_path.is_none() {
        return crate::output::write_file(&a.output, |w| write_csv(cols, grid, w));
    }
    let table = if parquet {
        crate::output::prepare_bytes(&a.output, &parquet_bytes(cols, grid)?)?
    } else {
        crate::output::prepare(&a.output, |w| write_csv(cols, grid, w))?
    };
    let mut pending = vec![table];
    if let Some(p) = sidecar_path {
        pending.push(crate::output::prepare_json(p, &t.sidecar)?);
    }
    crate::output::commit_all(pending)
}
