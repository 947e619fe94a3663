//! The every-field decode (`Ulog::columns`, `Dataset::columns`): against values written by
//! hand, against pyulog 1.3.0's outputs for the shared logs (read in place from `../shared`),
//! and value for value against the row decode (`Layout::value`).

use std::path::PathBuf;

use drivecycle_ulog::{pyfmt, BaseType, Column, ReadOptions, Ulog, Value, Writer};

/// `../shared/data` beside the checkout, or `None` (with a printed reason) when it is absent.
fn shared_data() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        println!("skipped: ../shared is absent beside the checkout");
        None
    }
}

fn shared_logs(data: &std::path::Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = ["ulog", "derived"]
        .iter()
        .filter_map(|d| std::fs::read_dir(data.join(d)).ok())
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ulg"))
        .collect();
    v.sort();
    v
}

/// Every column of every dataset equals the row decode of the same field, bit for bit, and
/// the streamed (owned) log gives the same columns as the in-place one.
fn check_against_rows(log: &Ulog<'_>, name: &str) -> usize {
    let all = log.columns();
    assert_eq!(all.len(), log.datasets.len(), "{name}");
    let mut values = 0;
    for (d, cols) in log.datasets.iter().zip(&all) {
        assert!(cols == &d.columns(), "{name} {}", d.name);
        assert_eq!(cols.len(), d.fields().len(), "{name} {}", d.name);
        for (f, c) in d.fields().iter().zip(cols) {
            assert_eq!(c.ty(), f.ty, "{name} {}.{}", d.name, f.name);
            assert_eq!(c.len(), d.len(), "{name} {}.{}", d.name, f.name);
            for (i, row) in d.rows().enumerate() {
                assert_eq!(
                    c.value(i),
                    d.layout.value(f, row),
                    "{name} {}.{} sample {i}",
                    d.name,
                    f.name
                );
                values += 1;
            }
        }
    }
    values
}

/// timestamp, x, s, ok, id, d.
type Row = (u64, [f32; 2], i8, u8, [u8; 2], f64);

#[test]
fn hand_written_values_come_back_in_their_types() {
    let mut w = Writer::new(Vec::new(), 0).unwrap();
    w.format_text("t:uint64_t timestamp;float[2] x;int8_t s;bool ok;char[2] id;double d;")
        .unwrap();
    w.add_logged(0, 3, "t").unwrap();
    // 8 + 2 × 4 + 1 + 1 + 2 + 8 = 28 bytes a sample.
    let rows: [Row; 3] = [
        (1_000, [1.5, -0.0], -128, 1, *b"ab", 1e300),
        (2_000, [f32::NAN, 3.25], 127, 0xff, *b"c\0", -2.5),
        (
            u64::MAX,
            [f32::INFINITY, 0.1],
            0,
            2,
            [0xff, 0],
            f64::MIN_POSITIVE,
        ),
    ];
    for (t, x, s, ok, id, d) in rows {
        let mut r = Vec::new();
        r.extend_from_slice(&t.to_le_bytes());
        r.extend_from_slice(&x[0].to_le_bytes());
        r.extend_from_slice(&x[1].to_le_bytes());
        r.push(s as u8);
        r.push(ok);
        r.extend_from_slice(&id);
        r.extend_from_slice(&d.to_le_bytes());
        w.data(3, &r).unwrap();
    }
    let bytes = w.finish().unwrap();
    let log = Ulog::parse(&bytes, "hand").unwrap();
    let cols = log.columns().remove(0);
    let x0: Vec<u32> = match &cols[1] {
        Column::Float(v) => v.iter().map(|x| x.to_bits()).collect(),
        c => panic!("x[0] is {:?}", c.ty()),
    };
    assert_eq!(
        cols[0],
        Column::UInt64(vec![1_000, 2_000, u64::MAX]),
        "timestamp"
    );
    assert_eq!(
        x0,
        [
            1.5f32.to_bits(),
            f32::NAN.to_bits(),
            f32::INFINITY.to_bits()
        ]
    );
    match &cols[2] {
        // -0.0 keeps its sign bit.
        Column::Float(v) => assert_eq!(v[0].to_bits(), 0x8000_0000),
        c => panic!("x[1] is {:?}", c.ty()),
    }
    assert_eq!(cols[3], Column::Int8(vec![-128, 127, 0]));
    // Bools keep the logged byte (pyulog's int8: 0xff is -1 in ulog2csv).
    assert_eq!(cols[4], Column::Bool(vec![1, 0xff, 2]));
    assert_eq!(cols[4].value(1), Some(Value::Bool(0xff)));
    assert_eq!(cols[5], Column::Char(vec![b'a', b'c', 0xff]));
    assert_eq!(cols[6], Column::Char(vec![b'b', 0, 0]));
    assert_eq!(
        cols[7],
        Column::Double(vec![1e300, -2.5, f64::MIN_POSITIVE])
    );
    assert_eq!(cols[7].ty(), BaseType::Double);
    // NaN equals itself, -0.0 is not 0.0 (the bits, as `Value`).
    assert_eq!(cols[1], Column::Float(vec![1.5, f32::NAN, f32::INFINITY]));
    assert_ne!(cols[2], Column::Float(vec![0.0, 3.25, 0.1]));
    assert_eq!(cols[7].value(3), None);

    // The same from a stream (samples copied, not borrowed).
    let streamed = Ulog::read(&bytes[..], "hand", &ReadOptions::default()).unwrap();
    assert!(streamed.columns() == log.columns());
}

/// pyulog 1.3.0's `summary.json`: samples per topic instance and the flattened fields with
/// their C types, for every shared log.
#[test]
fn shared_logs_give_pyulogs_topics_and_every_value_equals_the_row_decode() {
    let Some(data) = shared_data() else { return };
    let mut checked = 0;
    for path in shared_logs(&data) {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&path).unwrap();
        let log = Ulog::parse(&bytes, &stem).unwrap();
        let values = check_against_rows(&log, &stem);
        let streamed = Ulog::read(&bytes[..], &stem, &ReadOptions::default()).unwrap();
        assert!(streamed.columns() == log.columns(), "{stem}: streamed");
        // The same on any number of threads, in the datasets' order (the shares are balanced
        // by bytes, so on three threads the largest dataset is decoded first, elsewhere).
        let one = log.columns_on(1);
        for threads in [2, 3, 7] {
            assert!(log.columns_on(threads) == one, "{stem}: {threads} threads");
            assert!(
                streamed.columns_on(threads) == one,
                "{stem}: streamed, {threads}"
            );
        }

        let summary = ["ref", "derived/ref"]
            .iter()
            .map(|r| data.join(r).join(&stem).join("summary.json"))
            .find(|p| p.is_file());
        let Some(summary) = summary else { continue };
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        let all = log.columns();
        for t in s["topics"].as_array().unwrap() {
            let (name, multi) = (t["name"].as_str().unwrap(), t["multi_id"].as_u64().unwrap());
            let Some(ix) = log
                .datasets
                .iter()
                .position(|d| d.name == name && d.multi_id as u64 == multi)
            else {
                // pyulog lists topics without samples too; we keep only those with samples.
                assert_eq!(t["n_samples"], 0, "{stem} {name}");
                continue;
            };
            let (d, cols) = (&log.datasets[ix], &all[ix]);
            let fields = t["fields"].as_array().unwrap();
            // pyulog's field list is the flattened layout without trailing padding, as ours.
            assert_eq!(fields.len(), cols.len(), "{stem} {name}");
            for ((f, c), pf) in d.fields().iter().zip(cols).zip(fields) {
                assert_eq!(pf[0].as_str(), Some(f.name.as_str()), "{stem} {name}");
                assert_eq!(pf[1].as_str(), Some(c.ty().c_name()), "{stem} {name}");
                assert_eq!(
                    c.len() as u64,
                    t["n_samples"].as_u64().unwrap(),
                    "{stem} {name}.{}",
                    f.name
                );
            }
            let Some(ts) = d.layout.field_index("timestamp").map(|i| &cols[i]) else {
                continue;
            };
            assert_eq!(
                ts.value(0).and_then(|v| v.as_i128()),
                t["first_timestamp_us"].as_i64().map(i128::from),
                "{stem} {name}"
            );
            assert_eq!(
                ts.value(ts.len() - 1).and_then(|v| v.as_i128()),
                t["last_timestamp_us"].as_i64().map(i128::from),
                "{stem} {name}"
            );
        }
        checked += values;
    }
    // 13 shared logs; pyulog_sample.ulg alone has 891 518 values (pyulog: 64 542 samples over
    // 15 topic instances of 300 fields in all).
    assert!(checked > 1_000_000, "{checked} values checked");
}

/// Every cell of `ulog2csv`'s GPS files (pyulog 1.3.0, `ref/<log>/csv/`), printed from the
/// columns as NumPy prints it, equals the reference text.
#[test]
fn columns_print_as_ulog2csv_wrote_them() {
    let Some(data) = shared_data() else { return };
    let mut cells = 0;
    for path in shared_logs(&data) {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let Ok(dir) = std::fs::read_dir(data.join("ref").join(&stem).join("csv")) else {
            continue;
        };
        let bytes = std::fs::read(&path).unwrap();
        let log = Ulog::parse(&bytes, &stem).unwrap();
        let all = log.columns();
        for csv in dir.filter_map(|e| e.ok().map(|e| e.path())) {
            let file = csv.file_stem().unwrap().to_string_lossy().into_owned();
            let Some((ix, d)) = log
                .datasets
                .iter()
                .enumerate()
                .find(|(_, d)| file == format!("{stem}_{}_{}", d.name, d.multi_id))
            else {
                panic!("{file}: no such dataset");
            };
            let text = std::fs::read_to_string(&csv).unwrap();
            let mut lines = text.lines();
            let header: Vec<&str> = lines.next().unwrap().split(',').collect();
            // Char arrays are joined into one text column; the GPS topics have none.
            let cols: Vec<&Column> = header
                .iter()
                .map(|h| &all[ix][d.layout.field_index(h).unwrap()])
                .collect();
            let mut n = 0;
            for (i, line) in lines.enumerate() {
                for (cell, c) in line.split(',').zip(&cols) {
                    assert_eq!(pyfmt::np_value(c.value(i).unwrap()), cell, "{file} row {i}");
                    cells += 1;
                }
                n += 1;
            }
            assert_eq!(n, d.len(), "{file}");
        }
    }
    assert!(cells > 10_000, "{cells} cells checked");
}
