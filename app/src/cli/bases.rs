//! `waverad bases`.

use waverad::wavelet::all_bases;

/// Options of `waverad bases`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Row<'a> {
    name: &'a str,
    family: &'a str,
    orthogonal: bool,
    filter_len: usize,
    source: &'a str,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let rows: Vec<Row> = all_bases()
        .iter()
        .map(|b| Row {
            name: &b.name,
            family: b.family.label(),
            orthogonal: b.orthogonal,
            filter_len: b.filter_len(),
            source: b.source,
        })
        .collect();
    if a.json {
        return crate::cli::print_json(&rows);
    }
    println!(
        "{:<10} {:<26} {:<11} {:>4}  source",
        "name", "family", "orthogonal", "taps"
    );
    for r in &rows {
        println!(
            "{:<10} {:<26} {:<11} {:>4}  {}",
            r.name,
            r.family,
            if r.orthogonal { "yes" } else { "no" },
            r.filter_len,
            r.source
        );
    }
    println!("{} bases", rows.len());
    Ok(())
}
