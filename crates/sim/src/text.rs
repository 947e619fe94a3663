//! What `drivecycle vehicle`, `analyze`, `sim`, `sweep` and `size-battery` print: each typed
//! result as the text a person reads, every line within 80 columns.

use std::fmt::{self, Write};
use std::path::Path;

use crate::{GearReport, SizingBasis, SizingRequest, SizingResult, Summary, SweepRow, Vehicle};

/// The text `f` writes; writing to a `String` cannot fail.
fn text(f: impl FnOnce(&mut String) -> fmt::Result) -> String {
    let mut s = String::new();
    let _ = f(&mut s);
    s
}

/// `vehicle --vehicle FILE`: the file is valid, and what it holds.
pub fn vehicle_check(path: &Path, v: &Vehicle) -> String {
    text(|o| {
        let pack = v.pack();
        writeln!(o, "{}: valid", path.display())?;
        writeln!(o, "  name            {}", v.name)?;
        writeln!(o, "  mass            {:.1} kg", v.mass_kg())?;
        writeln!(o, "  frontal area    {:.3} m²", v.frontal_area_m2())?;
        writeln!(
            o,
            "  gear            {} (overall ratio {:.4})",
            v.gearbox.selected_gear,
            v.selected_ratio()
        )?;
        writeln!(
            o,
            "  pack            {:.1} V, {:.1} A·h, {:.2} kWh, {:.1} mΩ, {:.0} A max",
            pack.voltage_v,
            pack.capacity_ah,
            pack.energy_kwh(),
            pack.resistance_ohm * 1000.0,
            pack.max_discharge_current_a
        )
    })
}

/// `analyze`: the vehicle, the speed in each gear, each cycle's demand per gear against the
/// motor's envelope, and the gear recommended.
pub fn gear_report(v: &Vehicle, report: &GearReport) -> String {
    text(|o| {
        writeln!(
            o,
            "Vehicle: {} ({:.0} kg); motor {:.0} N·m, {:.0} kW, {:.0}–{:.0} rpm",
            v.name,
            v.mass_kg(),
            v.motor.peak_torque_nm,
            v.motor.peak_power_kw,
            v.motor.base_speed_rpm,
            v.motor.max_speed_rpm
        )?;
        writeln!(o)?;
        writeln!(o, "Speed in each gear (Table 6)")?;
        writeln!(
            o,
            "{:>4} {:>8} {:>14} {:>14}",
            "gear",
            "ratio",
            format!("@{:.0}rpm_kmh", v.motor.max_speed_rpm),
            format!("@{:.0}rpm_kmh", v.motor.base_speed_rpm)
        )?;
        for s in &report.gear_speeds {
            writeln!(
                o,
                "{:>4} {:>8.4} {:>14.3} {:>14.3}",
                s.gear, s.overall_ratio, s.speed_at_max_rpm_kmh, s.speed_at_base_rpm_kmh
            )?;
        }
        for an in &report.cycles {
            writeln!(o)?;
            writeln!(
                o,
                "{}: {:.3} km in {:.0} s; peak traction power {:.2} kW at t = {} s; \
                 traction energy {:.0} Wh = {:.1} Wh/km",
                an.cycle,
                an.distance_km,
                an.duration_s,
                an.peak_power_kw,
                an.peak_power_time_s,
                an.traction_energy_wh,
                an.wh_per_km
            )?;
            writeln!(
                o,
                "{:>4} {:>8} {:>14} {:>13}  envelope",
                "gear", "ratio", "max_torque_nm", "max_motor_rpm"
            )?;
            for g in &an.gears {
                let verdict = if g.violations.is_empty() {
                    "inside".to_string()
                } else {
                    let parts: Vec<String> = g
                        .violations
                        .iter()
                        .map(|x| format!("{} {:.1} > {:.1}", x.limit.as_str(), x.value, x.allowed))
                        .collect();
                    format!("exceeds {}", parts.join(", "))
                };
                writeln!(
                    o,
                    "{:>4} {:>8.4} {:>14.1} {:>13.0}  {}",
                    g.gear, g.overall_ratio, g.max_torque_nm, g.max_motor_speed_rpm, verdict
                )?;
            }
        }
        writeln!(o)?;
        writeln!(o, "Recommended gear: {}", report.recommendation.reason)
    })
}

/// `sim`: the summary of a forward run of `v`, label and figures a line each, wrapped within
/// 80 columns.
pub fn summary(s: &Summary, v: &Vehicle) -> String {
    fit_80(&text(|o| summary_lines(o, s, v)))
}

/// The summary's lines, before they are wrapped.
fn summary_lines(o: &mut String, s: &Summary, v: &Vehicle) -> fmt::Result {
    let e = &s.energy;
    writeln!(
        o,
        "{} on {}, gear {}, regen {} %",
        s.vehicle,
        s.cycle,
        s.gear,
        (s.regen_share * 1e4).round() / 1e2
    )?;
    writeln!(
        o,
        "  distance           {:.3} km driven ({:.3} km asked) in {} s",
        s.distance_km, s.cycle_distance_km, s.duration_s
    )?;
    writeln!(
        o,
        "  battery energy     {:.3} kWh net at the terminals ({:.3} out, {:.3} in) = {:.1} Wh/km",
        e.battery_net_kwh, e.battery_out_kwh, e.battery_in_kwh, s.wh_per_km
    )?;
    writeln!(
        o,
        "  regenerated        {:.3} kWh = {:.1} % of the consumption without regeneration",
        e.regen_kwh, s.regen_share_of_consumption_pct
    )?;
    writeln!(
        o,
        "  where it went      traction {:.3}, motor loss {:.3}, driveline loss {:.3}, aux {:.3}, \
         battery heat {:.3} kWh",
        e.traction_kwh, e.motor_loss_kwh, e.driveline_loss_kwh, e.aux_kwh, e.battery_loss_kwh
    )?;
    writeln!(
        o,
        "  state of charge    {:.2} % → {:.2} %{}",
        s.soc_start_pct,
        s.soc_final_pct,
        s.depleted_at_s
            .map_or(String::new(), |t| format!(" (empty at t = {t} s)"))
    )?;
    writeln!(
        o,
        "  range              {} by SoC (section 3.10), {} on usable energy",
        s.range_soc_km
            .map_or("— (no SoC drop)".to_string(), |r| format!("{r:.1} km")),
        s.range_energy_km
            .map_or("—".to_string(), |r| format!("{r:.1} km"))
    )?;
    writeln!(
        o,
        "  battery current    {:.1} A max discharge (pack limit {:.0} A{}), {:.1} A max regen; \
         lowest voltage {:.1} V",
        s.max_discharge_current_a,
        s.pack_max_discharge_current_a,
        if s.time_over_current_limit_s > 0.0 {
            format!(", exceeded for {} s", s.time_over_current_limit_s)
        } else {
            String::new()
        },
        s.max_regen_current_a,
        s.min_terminal_voltage_v
    )?;
    limit_lines(o, s)?;
    if v.battery.thermal.is_some() {
        writeln!(
            o,
            "  cell temperature   {:.1} °C at the end, {:.1} °C highest",
            s.final_cell_temperature_c, s.max_cell_temperature_c
        )?;
    }
    if s.gear_shifts > 0 {
        writeln!(o, "  gearbox            {} gear changes", s.gear_shifts)?;
    }
    writeln!(
        o,
        "  cycle following    max error {:.2} km/h, RMS {:.2} km/h, {} s outside ±2 km/h",
        s.max_speed_error_kmh, s.rms_speed_error_kmh, s.time_outside_2kmh_s
    )
}

/// The summary's limits, motor and time-at-a-limit lines.
fn limit_lines(o: &mut String, s: &Summary) -> fmt::Result {
    let over = |t: f64| {
        if t > 0.0 {
            format!(" (over for {t:.1} s)")
        } else {
            String::new()
        }
    };
    let kw = |x: Option<f64>| x.map_or("none".to_string(), |k| format!("{k:.1} kW"));
    writeln!(
        o,
        "  limits             {}: charge current {:.1} A of {:.0} A{}; battery power {:.2} kW out \
         (limit {}){}, {:.2} kW in (limit {}){}; motor speed {:.0} of {:.0} rpm{}",
        if s.limits_enforced {
            "enforced"
        } else {
            "reported only"
        },
        s.max_regen_current_a,
        s.pack_max_charge_current_a,
        over(s.time_over_charge_current_limit_s),
        s.peak_battery_power_kw,
        kw(s.battery_discharge_power_limit_kw),
        over(s.time_over_discharge_power_limit_s),
        s.peak_battery_charge_power_kw,
        kw(s.battery_charge_power_limit_kw),
        over(s.time_over_charge_power_limit_s),
        s.max_motor_speed_rpm,
        s.motor_max_speed_rpm,
        over(s.time_over_motor_speed_limit_s)
    )?;
    writeln!(
        o,
        "  motor              peak {:.2} kW, regen {:.2} kW; torque {:.1} to {:.1} N·m; \
         loss {:.2}–{:.2} kW",
        s.peak_motor_power_kw,
        s.peak_regen_power_kw,
        s.min_torque_nm,
        s.max_torque_nm,
        s.min_motor_loss_kw,
        s.max_motor_loss_kw
    )?;
    writeln!(
        o,
        "  at a limit         torque {} s, regen {} s, battery {} s, motor speed {} s, \
         adhesion {} s",
        s.time_at_torque_limit_s,
        s.time_at_regen_limit_s,
        s.time_battery_limited_s,
        s.time_at_motor_speed_limit_s,
        s.time_at_adhesion_limit_s
    )
}

/// `sweep`: two tables that fit 80 columns, the forward model's results, then the
/// quasi-static demand (the study's section 4.3), each row keyed by the value of the parameter
/// `name` and the cycle.
pub fn sweep(name: &str, rows: &[SweepRow]) -> String {
    text(|o| {
        let pw = name.len().max(8);
        let cw = rows.iter().map(|r| r.cycle.len()).max().unwrap_or(0).max(5);
        let value = |r: &SweepRow| format!("{}", (r.value * 1e6).round() / 1e6);
        writeln!(o, "Forward model:")?;
        writeln!(
            o,
            "{name:>pw$} {:<cw$} {:>9} {:>7} {:>6} {:>11} {:>8} {:>7}",
            "cycle", "torque_nm", "peak_kw", "wh_km", "soc_end_pct", "range_km", "i_max_a"
        )?;
        for r in rows {
            writeln!(
                o,
                "{:>pw$} {:<cw$} {:>9.1} {:>7.2} {:>6.1} {:>11.2} {:>8} {:>7.1}",
                value(r),
                r.cycle,
                r.max_torque_nm,
                r.peak_motor_power_kw,
                r.wh_per_km,
                r.soc_final_pct,
                r.range_soc_km.map_or("—".into(), |x| format!("{x:.1}")),
                r.max_discharge_current_a
            )?;
        }
        writeln!(
            o,
            "Quasi-static demand in the selected gear (study section 4.3):"
        )?;
        writeln!(
            o,
            "{name:>pw$} {:<cw$} {:>9} {:>7} {:>6}",
            "cycle", "torque_nm", "peak_kw", "wh_km"
        )?;
        for r in rows {
            writeln!(
                o,
                "{:>pw$} {:<cw$} {:>9.1} {:>7.2} {:>6.1}",
                value(r),
                r.cycle,
                r.qs_max_torque_nm,
                r.qs_peak_power_kw,
                r.qs_wh_per_km
            )?;
        }
        Ok(())
    })
}

/// `size-battery`: each cycle's energy per km, the design point, and the pack for `req`,
/// wrapped within 80 columns.
pub fn sizing(req: &SizingRequest, r: &SizingResult) -> String {
    fit_80(&text(|o| {
        let cell = &req.cell;
        writeln!(
            o,
            "Energy per km (quasi-static at the wheels | forward model at the battery):"
        )?;
        for c in &r.cycles {
            writeln!(
                o,
                "  {:<12} {:>7.1} Wh/km | {:>7.1} Wh/km",
                c.cycle, c.quasi_static_wh_per_km, c.forward_wh_per_km
            )?;
        }
        let basis = match req.basis {
            SizingBasis::QuasiStatic => "quasi-static, the study's method",
            SizingBasis::Forward => "forward model, within the SoC window",
        };
        writeln!(
            o,
            "Sizing for {} km at {:.1} Wh/km ({}{}): {:.3} kWh needed",
            req.range_km,
            r.design_wh_per_km,
            basis,
            r.design_cycle
                .as_ref()
                .map_or(String::new(), |c| format!(", from {c}")),
            r.energy_needed_kwh
        )?;
        writeln!(
            o,
            "Cells: {:.2} V {:.0} A·h, {:.0} A max, {:.2} kg",
            cell.voltage_v, cell.capacity_ah, cell.max_discharge_current_a, cell.mass_kg
        )?;
        writeln!(
            o,
            "  series           {} for {:.0} V → {:.1} V",
            r.series, req.controller_voltage_v, r.pack_voltage_v
        )?;
        writeln!(
            o,
            "  parallel         {} for the energy, {} for the current → {}",
            r.parallel_for_energy, r.parallel_for_current, r.parallel
        )?;
        writeln!(
            o,
            "  pack             {}S{}P = {} cells, {:.1} A·h, {:.2} kWh, {:.1} kg of cells",
            r.series, r.parallel, r.cells, r.pack_capacity_ah, r.pack_energy_kwh, r.cell_mass_kg
        )?;
        writeln!(
            o,
            "  peak current     {:.0} kW / {:.0} V = {:.1} A against {:.0} A: {}",
            req.peak_power_kw,
            req.controller_voltage_v,
            r.peak_current_a,
            r.pack_max_current_a,
            if r.current_ok { "ok" } else { "TOO HIGH" }
        )?;
        if let Some(range) = r.sized_range_km {
            writeln!(
                o,
                "  forward check    {:.1} km range by SoC, {:.1} A max battery current at {:.0} kg{}",
                range,
                r.sized_max_current_a,
                r.sized_vehicle_mass_kg,
                r.design_cycle
                    .as_ref()
                    .or(r.cycles.first().map(|c| &c.cycle))
                    .map_or(String::new(), |c| format!(" on {c}"))
            )?;
        }
        Ok(())
    }))
}

/// `text` with every line over 80 columns wrapped at spaces, continuation lines indented to
/// where the line's value starts (after a label and a run of two or more spaces), so label–value
/// summaries stay within 80 columns.
fn fit_80(text: &str) -> String {
    const WIDTH: usize = 80;
    let mut out = String::with_capacity(text.len() + 64);
    for line in text.lines() {
        let chars: Vec<char> = line.chars().collect();
        if chars.len() <= WIDTH {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        // The value starts after the first run of two spaces that follows a non-space.
        let lead = chars.iter().take_while(|c| **c == ' ').count();
        let hang = (lead..chars.len().saturating_sub(1))
            .find(|&i| chars[i] == ' ' && chars[i + 1] == ' ' && i > lead)
            .map(|i| i + chars[i..].iter().take_while(|c| **c == ' ').count())
            .filter(|&h| h < WIDTH / 2)
            .unwrap_or(lead + 2);
        let mut rest: &[char] = &chars;
        let mut first = true;
        while !rest.is_empty() {
            let room = if first { WIDTH } else { WIDTH - hang };
            if !first {
                out.extend(std::iter::repeat_n(' ', hang));
            }
            if rest.len() <= room {
                out.extend(rest);
                out.push('\n');
                break;
            }
            // Break at the last space that leaves the line within the width.
            let cut = rest[..=room]
                .iter()
                .rposition(|&c| c == ' ')
                .filter(|&k| k > 0 && (!first || k > hang))
                .unwrap_or(room);
            out.extend(
                rest[..cut]
                    .iter()
                    .rev()
                    .skip_while(|c| **c == ' ')
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev(),
            );
            out.push('\n');
            rest = &rest[cut..];
            while rest.first() == Some(&' ') {
                rest = &rest[1..];
            }
            first = false;
        }
    }
    out
}
#[cfg(test)]
mod tests {
    use super::fit_80;

    #[test]
    fn long_label_value_lines_wrap_under_their_value() {
        // 21 columns of label, then a value of 30 five-letter words (179 columns in all):
        // broken at spaces into lines of at most 80, continued at column 21.
        let value = vec!["abcde"; 30].join(" ");
        let line = format!("  limits             {value}");
        let out = fit_80(&format!("short line\n{line}\n"));
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], "short line");
        assert!(lines.iter().all(|l| l.chars().count() <= 80), "{out}");
        assert!(lines[1].starts_with("  limits             abcde"));
        assert!(
            lines[2..]
                .iter()
                .all(|l| l.starts_with(&" ".repeat(21)) && !l[21..].starts_with(' ')),
            "{out}"
        );
        // Nothing lost: the words, in order.
        let words: Vec<&str> = out.split_whitespace().collect();
        assert_eq!(words.len(), 2 + 1 + 30);
        assert!(words[3..].iter().all(|w| *w == "abcde"));
    }
}
