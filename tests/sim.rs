//! The simulator commands end to end: `vehicle`, `analyze`, `sim`, `sweep`, `size-battery`.

use std::path::Path;

use crate::util::*;

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(args)).expect("JSON output")
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("a number")
}

fn within(got: f64, want: f64, pct: f64) -> bool {
    ((got - want) / want).abs() * 100.0 <= pct
}

/// A run that must fail: its stderr.
fn fails(args: &[&str]) -> String {
    let o = run(args);
    assert!(!o.status.success(), "drivecycle {args:?} should fail");
    assert_eq!(o.status.code(), Some(1));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn vehicle_prints_the_default_file_which_loads_back() {
    let text = ok(&["vehicle"]);
    assert!(text.contains("curb_kg = 1355.0") && text.contains("# section 3.4.1.1"));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("mine.toml");
    std::fs::write(&p, &text).unwrap();
    let out = ok(&["vehicle", "--vehicle", p.to_str().unwrap()]);
    assert!(out.contains("valid") && out.contains("1450.0 kg"), "{out}");
    assert!(out.contains("96.0 V, 200.0 A·h, 19.20 kWh"), "{out}");
}

#[test]
fn analyze_reproduces_tables_6_7_and_10_and_picks_the_gear() {
    let a = json(&["analyze", "hwfet", "wltc2", "--json"]);
    // Table 6, 2nd gear: 114.01 / 47.5 km/h (the study truncates 114.0197 and 47.508).
    let g2 = &a["gear_speeds"][1];
    assert!((f(&g2["speed_at_max_rpm_kmh"]) - 114.0197).abs() < 1e-3);
    assert!((f(&g2["speed_at_base_rpm_kmh"]) - 47.508).abs() < 1e-3);
    // Table 7 (HWFET) within 1 %.
    let hw = &a["cycles"][0];
    for (g, want) in hw["gears"]
        .as_array()
        .unwrap()
        .iter()
        .zip([67.0, 117.0, 169.0, 222.0, 264.0])
    {
        assert!(within(f(&g["max_torque_nm"]), want, 1.0), "{g}");
    }
    // Table 10, HWFET row: 2867 Wh, 28.5 kW.
    assert!(within(f(&hw["traction_energy_wh"]), 2867.0, 1.0));
    assert!(within(f(&hw["peak_power_kw"]), 28.5, 1.0));
    // Section 4.1.3 on these two cycles: 3rd gear; 4th fails HWFET's torque.
    assert_eq!(a["recommendation"]["gear"], 3);
    assert_eq!(a["recommendation"]["decided_by"]["cycle"], "hwfet");
    assert_eq!(
        a["recommendation"]["decided_by"]["violation"]["limit"],
        "torque"
    );
    let text = ok(&["analyze", "hwfet"]);
    assert!(text.contains("Recommended gear: gear 3"), "{text}");
}

#[test]
fn sim_writes_steps_and_summary_that_agree() {
    let dir = tempfile::tempdir().unwrap();
    let steps = dir.path().join("steps.csv");
    let summary = dir.path().join("summary.json");
    let text = ok(&[
        "sim",
        "hwfet",
        "--out",
        steps.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(text.contains("range") && text.contains("Wh/km"), "{text}");
    let csv = std::fs::read_to_string(&steps).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,target_speed_kmh,speed_kmh,gear,motor_speed_rpm,torque_nm,motor_power_kw,\
         motor_loss_kw,battery_power_kw,current_a,terminal_voltage_v,soc_pct,energy_out_kwh,\
         energy_regen_kwh,open_circuit_voltage_v,cell_temperature_c"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 766); // one per HWFET sample
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let last = rows.last().unwrap();
    assert_eq!(last[0], 765.0);
    assert!((last[11] - f(&s["soc_final_pct"])).abs() < 1e-4);
    assert!((last[12] - f(&s["energy"]["battery_out_kwh"])).abs() < 1e-5);
    assert!((last[13] - f(&s["energy"]["regen_kwh"])).abs() < 1e-5);
    let max_i = rows.iter().map(|r| r[9]).fold(f64::MIN, f64::max);
    assert!((max_i - f(&s["max_discharge_current_a"])).abs() < 1e-2);
    // Gear 2 all the way (section 4.1.3) and the SoC inside its window.
    assert!(rows
        .iter()
        .all(|r| r[3] == 2.0 && (5.0..=100.0).contains(&r[11])));
}

#[test]
fn sim_flags_override_the_vehicle_file() {
    let base = json(&["sim", "wltc2", "--json"]);
    assert_eq!(base["gear"], 2);
    assert_eq!(f(&base["regen_share"]), 0.5);
    let none = json(&["sim", "wltc2", "--json", "--regen-share", "0"]);
    let g3 = json(&["sim", "wltc2", "--json", "--gear", "3"]);
    assert_eq!(f(&none["energy"]["regen_kwh"]), 0.0);
    assert!(f(&none["energy"]["battery_net_kwh"]) > f(&base["energy"]["battery_net_kwh"]));
    assert_eq!(g3["gear"], 3);
    // A lower ratio needs more torque for the same wheel force.
    assert!(f(&g3["max_torque_nm"]) > f(&base["max_torque_nm"]));
    let pi = json(&["sim", "wltc2", "--json", "--controller", "pi"]);
    assert!(f(&pi["rms_speed_error_kmh"]) < f(&base["rms_speed_error_kmh"]));
    let e = fails(&["sim", "wltc2", "--gear", "7"]);
    assert!(e.contains("gear 7") && e.contains("1 to 5"), "{e}");
}

#[test]
fn a_shared_cycle_file_runs_like_the_bundled_one() {
    let Some(shared) = shared() else { return };
    let p = shared.join("cycles/wltc_class2.csv");
    let a = json(&["sim", p.to_str().unwrap(), "--json"]);
    let b = json(&["sim", "wltc2", "--json"]);
    assert_eq!(a["soc_final_pct"], b["soc_final_pct"]);
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn bad_input_fails_clearly_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("steps.csv");
    let summary = d.join("summary.json");
    let out_s = out.to_str().unwrap();
    let sum_s = summary.to_str().unwrap();
    let cases = [
        (
            write(d, "empty.csv", ""),
            vec!["empty.csv".to_string()],
            None,
        ),
        (
            write(d, "header.csv", "time_s,speed_kmh\n"),
            vec!["no samples".into()],
            None,
        ),
        (
            write(d, "back.csv", "time_s,speed_kmh\n0,0\n1,10\n0.5,12\n"),
            vec![
                "back.csv".into(),
                "line 4, column 1 `time_s`".into(),
                "strictly increase".into(),
            ],
            None,
        ),
        (
            write(d, "nan.csv", "time_s,speed_kmh\n0,0\n1,NaN\n2,3\n"),
            vec!["nan.csv".into(), "line 3".into()],
            None,
        ),
        (
            "hwfet".to_string(),
            vec!["typo.toml".into(), "peak_torqe_nm".into()],
            Some(write(
                d,
                "typo.toml",
                &drivecycle_sim::DEFAULT_VEHICLE_TOML
                    .replace("peak_torque_nm = 200.0", "peak_torqe_nm = 200.0"),
            )),
        ),
        (
            "hwfet".to_string(),
            vec![
                "neg.toml".into(),
                "motor.peak_power_kw".into(),
                "(0, ∞)".into(),
            ],
            Some(write(
                d,
                "neg.toml",
                &drivecycle_sim::DEFAULT_VEHICLE_TOML
                    .replace("peak_power_kw = 40.0", "peak_power_kw = -40.0"),
            )),
        ),
    ];
    for (cycle, needles, vehicle) in cases {
        let mut args = vec!["sim", cycle.as_str(), "--out", out_s, "--summary", sum_s];
        if let Some(v) = &vehicle {
            args.extend(["--vehicle", v.as_str()]);
        }
        let e = fails(&args);
        for n in &needles {
            assert!(e.contains(n.as_str()), "{cycle}: `{n}` not in: {e}");
        }
        assert!(!e.contains("panicked"), "{e}");
        assert!(!out.exists() && !summary.exists(), "{cycle} left a file");
        // Nothing else either (no temporary files left behind).
        let left: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .filter_map(|x| x.ok())
            .filter(|x| !x.file_name().to_string_lossy().ends_with(".csv"))
            .filter(|x| !x.file_name().to_string_lossy().ends_with(".toml"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }
}

#[test]
fn sweep_gives_one_row_per_value_and_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("sweep.csv");
    let a = json(&[
        "sweep",
        "--param",
        "mass_kg",
        "--from",
        "1360",
        "--to",
        "2127",
        "--steps",
        "3",
        "--cycle",
        "hwfet",
        "--cycle",
        "wltc2",
        "--json",
        "--out",
        p.to_str().unwrap(),
    ]);
    let rows = a["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    assert_eq!(f(&rows[0]["value"]), 1360.0);
    assert_eq!(rows[1]["cycle"], "wltc2");
    // Section 4.3.1: torque grows with mass on every cycle; HWFET stays under 200 N·m even at
    // the gross 2127 kg.
    assert!(f(&rows[4]["qs_max_torque_nm"]) > f(&rows[0]["qs_max_torque_nm"]));
    assert!(f(&rows[4]["qs_max_torque_nm"]) < 200.0);
    let csv = std::fs::read_to_string(&p).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("mass_kg,cycle,qs_max_torque_nm"));
    let text = ok(&[
        "sweep",
        "--param",
        "regen_share",
        "--from",
        "0",
        "--to",
        "0.8",
        "--steps",
        "5",
        "--cycle",
        "udds",
    ]);
    // Two tables, each a title, a header and the five values' rows.
    assert_eq!(text.lines().count(), 2 * (1 + 1 + 5), "{text}");
    let e = fails(&[
        "sweep",
        "--param",
        "regen_share",
        "--from",
        "0",
        "--to",
        "2",
        "--cycle",
        "udds",
    ]);
    assert!(e.contains("brakes.regen_share"), "{e}");
}

#[test]
fn size_battery_reproduces_section_4_2_2() {
    let a = json(&[
        "size-battery",
        "--range-km",
        "120",
        "--cycle",
        "hwfet",
        "--wh-per-km",
        "174.3",
        "--json",
    ]);
    // 120 km × 0.1743 kWh/km = 20.916 kWh; 40 kW / 96 V = 417 A; 30 in series; 2 strings of
    // 300 A carry it (60 cells, the study's choice) but hold only 19.2 kWh, so 3 are needed.
    assert!((f(&a["energy_needed_kwh"]) - 20.916).abs() < 1e-9);
    assert_eq!(f(&a["peak_current_a"]).round(), 417.0);
    assert_eq!(a["series"], 30);
    assert_eq!(a["parallel_for_current"], 2);
    assert_eq!(a["parallel_for_energy"], 3);
    assert_eq!(a["cells"], 90);
    assert_eq!(a["current_ok"], true);
    let text = ok(&["size-battery", "--range-km", "120", "--cycle", "hwfet"]);
    assert!(text.contains("30S3P = 90 cells"), "{text}");
    assert!(text.contains("416.7 A against 900 A: ok"), "{text}");
}

#[test]
fn a_20_hz_trace_runs_and_is_followed() {
    let Some(shared) = shared() else { return };
    // The JC08 dyno schedule logged at 20 Hz (24 079 samples, 8.172 km).
    let p = shared.join("cycles/jc08_dyno_schedule_20hz.csv");
    let s = json(&["sim", p.to_str().unwrap(), "--json"]);
    assert!(within(f(&s["cycle_distance_km"]), 8.172, 0.1));
    assert!(within(
        f(&s["distance_km"]),
        f(&s["cycle_distance_km"]),
        0.5
    ));
    assert!(f(&s["max_speed_error_kmh"]) < 2.0);
}
