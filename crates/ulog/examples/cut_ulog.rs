//! Cuts a small, sound ULog out of a real one, for the fuzz target's seed corpus
//! (`fuzz/make_corpus.sh`): the header, the flag bits (appended data dropped), the format
//! definitions a few topics need, the first few info and parameter messages, and in the data
//! section those topics' subscriptions with their first samples, with the first few logged
//! strings, syncs, dropouts and parameter changes, in the order of the source. A plain cut of
//! the first bytes holds only definitions (a PX4 log's run to 20–35 KB); this reaches the data
//! section in a few KB, and small inputs keep the target fast.
//!
//! `cargo run -p drivecycle-ulog --example cut_ulog -- SOURCE.ulg OUT.ulg [TOPICS] [SAMPLES] [SKIP]`
//! keeps TOPICS topic instances (default 3; the GPS topics first, then in subscription order
//! after skipping SKIP of them) with SAMPLES samples each (default 3).

use std::collections::{BTreeSet, HashMap};

use drivecycle_ulog::{kind, BaseType, Decoder, Event, Format, Message, TopicFilter};

const GPS: [&str; 3] = [
    "vehicle_gps_position",
    "sensor_gps",
    "vehicle_global_position",
];
/// Messages of each other kind kept.
const OTHERS: usize = 3;
/// Larger messages of other kinds are left out.
const MAX_OTHER_BYTES: usize = 512;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(src), Some(out)) = (args.next(), args.next()) else {
        return Err("usage: cut_ulog SOURCE.ulg OUT.ulg [TOPICS] [SAMPLES] [SKIP]".into());
    };
    let n_topics: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(3);
    let n_samples: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(3);
    let skip: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    let data = std::fs::read(&src)?;

    // Every sound message: (start, end, type, subscription, in the data section).
    let mut dec = Decoder::new(TopicFilter::All);
    let mut msgs = Vec::new();
    let mut pos = 0;
    loop {
        let step = dec.decode(data.get(pos..).unwrap_or_default(), true)?;
        if let Event::Message(m) = &step.event {
            msgs.push((
                pos + m.body.start - 3,
                pos + m.body.end,
                m.msg_type,
                m.sub,
                m.data_section,
            ));
        }
        pos += step.consumed;
        if step.event == Event::End {
            break;
        }
    }

    // The topic instances kept: GPS first, then the others in subscription order.
    let subs = dec.subscriptions();
    let mut order: Vec<usize> = (0..subs.len())
        .filter(|&i| GPS.contains(&subs[i].name.as_str()))
        .collect();
    let others: Vec<usize> = (0..subs.len())
        .filter(|i| !order.contains(i))
        .skip(skip)
        .collect();
    order.extend(others);
    order.truncate(n_topics);
    let keep: BTreeSet<u32> = order.iter().map(|&i| i as u32).collect();

    // The formats those topics need, nested types included.
    let formats: &HashMap<String, Format> = dec.formats();
    let mut needed: BTreeSet<String> = BTreeSet::new();
    let mut todo: Vec<String> = order.iter().map(|&i| subs[i].name.clone()).collect();
    while let Some(t) = todo.pop() {
        if let Some(f) = formats.get(&t) {
            if needed.insert(t) {
                for field in &f.fields {
                    if BaseType::parse(&field.type_name).is_none() {
                        todo.push(field.type_name.clone());
                    }
                }
            }
        }
    }

    let mut outb: Vec<u8> = data.get(..16).ok_or("no header")?.to_vec();
    let mut counts: HashMap<(u8, bool), usize> = HashMap::new();
    let mut samples: HashMap<u32, usize> = HashMap::new();
    for &(start, end, ty, sub, data_section) in &msgs {
        let m = &data[start..end];
        let body = &data[start + 3..end];
        let take = match ty {
            kind::FLAG_BITS => {
                let mut b = m.to_vec();
                // No appended data: its offsets would point past the cut.
                if let Some(x) = b.get_mut(3 + 8) {
                    *x &= !1;
                }
                for x in b.iter_mut().skip(3 + 16).take(24) {
                    *x = 0;
                }
                outb.extend_from_slice(&b);
                false
            }
            kind::FORMAT => matches!(
                Message::parse(ty, body),
                Ok(Message::Format(f)) if needed.contains(&f.name)
            ),
            kind::ADD_LOGGED => sub.is_some_and(|s| keep.contains(&s)),
            kind::DATA => match sub {
                Some(s) if keep.contains(&s) => {
                    let n = samples.entry(s).or_default();
                    *n += 1;
                    *n <= n_samples
                }
                _ => false,
            },
            // Large info values (a log's whole boot output, 50 KB) would make the seed large.
            _ if end - start > MAX_OTHER_BYTES => false,
            _ => {
                let n = counts.entry((ty, data_section)).or_default();
                *n += 1;
                *n <= OTHERS
            }
        };
        if take {
            outb.extend_from_slice(m);
        }
    }
    std::fs::write(&out, &outb)?;
    println!("{out}: {} bytes, topics {:?}", outb.len(), {
        order
            .iter()
            .map(|&i| format!("{}:{}", subs[i].name, subs[i].multi_id))
            .collect::<Vec<_>>()
    });
    Ok(())
}
