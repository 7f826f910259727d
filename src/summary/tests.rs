//! Tests of the summary: it reads back what it wrote, and refuses a field missing or renamed.

use super::*;

/// A run's summary as `biped train` writes it.
fn written() -> serde_json::Value {
    serde_json::to_value(fixtures::good_run(1)).unwrap()
}

fn read(value: &serde_json::Value) -> Result<RunSummary> {
    static FILES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = FILES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("biped-summary-{}-{n}.json", std::process::id()));
    std::fs::write(&path, value.to_string()).unwrap();
    let summary = RunSummary::read(&path);
    std::fs::remove_file(&path).unwrap();
    summary
}

#[test]
fn a_written_summary_reads_back_equal() {
    let value = written();
    let back = read(&value).unwrap();
    assert_eq!(serde_json::to_value(&back).unwrap(), value);
}

#[test]
fn a_missing_or_renamed_field_is_refused_by_name() {
    // Removed at the top, in a seed, in a flattened window, and a
    // walking field that balance writes as null.
    for (path, field) in [
        (&[][..], "episodes"),
        (&["per_seed", "0"][..], "falls_last_100"),
        (&["mean"][..], "stay_fraction_reached_first_100"),
        (
            &["random_policy", "per_seed", "0"][..],
            "walking_speed_m_per_min",
        ),
        (&[][..], "open_loop"),
    ] {
        for renamed in [false, true] {
            let mut value = written();
            let mut at = &mut value;
            for key in path {
                at = match key.parse::<usize>() {
                    Ok(i) => &mut at[i],
                    Err(_) => &mut at[*key],
                };
            }
            let object = at.as_object_mut().unwrap();
            let taken = object.remove(field).expect(field);
            if renamed {
                object.insert(format!("{field}_renamed"), taken);
            }
            let error = read(&value).unwrap_err().to_string();
            assert!(
                error.contains(&format!("`{field}`")) && error.contains(".json"),
                "{field}: {error}"
            );
        }
    }
}
