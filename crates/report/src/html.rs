//! A self-contained HTML report: one file, charts inlined as SVG, the font embedded, no network.
//!
//! The output depends only on its inputs (no clock, no random ids), so rendering the same results
//! twice gives byte-identical files.

use std::fmt::Write as _;

use base64::Engine as _;

use crate::Svg;

/// The whole report.
#[derive(Debug, Clone, Default)]
pub struct Document {
    /// Page title and top heading.
    pub title: String,
    /// Paragraphs under the heading (what was run, on what).
    pub intro: Vec<String>,
    /// The sections, in order; each gets an entry in the contents list.
    pub sections: Vec<Section>,
    /// A line at the very bottom (e.g. the tool and version).
    pub footer: String,
}

/// One titled part of the report.
#[derive(Debug, Clone, Default)]
pub struct Section {
    /// Anchor id: letters, digits and `-` (others are replaced).
    pub id: String,
    /// Heading text.
    pub heading: String,
    /// Content, in order.
    pub blocks: Vec<Block>,
}

/// One piece of content.
#[derive(Debug, Clone)]
pub enum Block {
    /// A paragraph of plain text.
    Paragraph(String),
    /// A highlighted remark (a warning or a conclusion).
    Note(String),
    /// A table.
    Table(Table),
    /// Label–value pairs laid out as a compact grid.
    Facts(Vec<(String, String)>),
    /// A chart with its caption.
    Figure {
        /// The chart.
        svg: Svg,
        /// Caption under it.
        caption: String,
    },
}

/// A table with a caption; numeric columns are right-aligned.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Caption above the table.
    pub caption: String,
    /// Column headers, with units.
    pub columns: Vec<Column>,
    /// Rows of cells, one per column.
    pub rows: Vec<Vec<Cell>>,
}

/// A table column.
#[derive(Debug, Clone)]
pub struct Column {
    /// Header text.
    pub name: String,
    /// Right-align (numbers).
    pub numeric: bool,
}

impl Column {
    /// A text column.
    pub fn text(name: impl Into<String>) -> Self {
        Column {
            name: name.into(),
            numeric: false,
        }
    }

    /// A numeric column.
    pub fn num(name: impl Into<String>) -> Self {
        Column {
            name: name.into(),
            numeric: true,
        }
    }
}

/// How a cell is emphasised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mark {
    /// No emphasis.
    #[default]
    Plain,
    /// Within limits / the recommended choice.
    Good,
    /// Beyond a limit.
    Bad,
    /// Bold, e.g. a total.
    Strong,
}

/// One table cell.
#[derive(Debug, Clone, Default)]
pub struct Cell {
    /// The text shown.
    pub text: String,
    /// Its emphasis.
    pub mark: Mark,
}

impl Cell {
    /// A plain cell.
    pub fn new(text: impl Into<String>) -> Self {
        Cell {
            text: text.into(),
            mark: Mark::Plain,
        }
    }

    /// A cell with emphasis.
    pub fn marked(text: impl Into<String>, mark: Mark) -> Self {
        Cell {
            text: text.into(),
            mark,
        }
    }
}

impl<T: Into<String>> From<T> for Cell {
    fn from(t: T) -> Self {
        Cell::new(t)
    }
}

/// Escapes text for HTML element content and double-quoted attributes.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

fn anchor(id: &str) -> String {
    let s: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    if s.is_empty() {
        "section".to_string()
    } else {
        s
    }
}

/// Hover read-outs, series toggles and zoom (MIT OR Apache-2.0, written for this project).
const INTERACTIVE_JS: &str = include_str!("../assets/interactive.js");

const CSS: &str = r#"
:root { --ink: #222; --muted: #666; --rule: #ddd; --bg: #fff; --tint: #f6f7f9;
        --good: #1b7f3b; --bad: #b2182b; }
* { box-sizing: border-box; }
html { font-family: "DrivecycleSans", "Noto Sans", sans-serif; color: var(--ink); background: var(--bg);
       font-size: 15px; line-height: 1.45; }
body { margin: 0 auto; max-width: 1180px; padding: 24px 28px 48px; }
h1 { font-size: 1.9rem; font-weight: 600; margin: 0 0 .4rem; }
h2 { font-size: 1.35rem; font-weight: 600; margin: 2.2rem 0 .6rem; padding-top: .6rem;
     border-top: 1px solid var(--rule); }
p { margin: .45rem 0; }
nav ol { columns: 2; margin: .6rem 0 0; padding-left: 1.4rem; }
nav a, a { color: #2a5d8f; text-decoration: none; }
.note { background: #fff8e1; border-left: 4px solid #e0b000; padding: .5rem .8rem; margin: .8rem 0; }
div.table { overflow-x: auto; margin: .4rem 0 1.2rem; }
table { border-collapse: collapse; font-size: .93rem; }
caption { text-align: left; font-weight: 600; padding: .3rem 0; }
th, td { padding: .28rem .7rem; border-bottom: 1px solid var(--rule); vertical-align: top; }
th { text-align: left; background: var(--tint); font-weight: 600; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
td.num, td:first-child { white-space: nowrap; }
td.good { color: var(--good); font-weight: 600; }
td.bad { color: var(--bad); font-weight: 600; }
td.strong { font-weight: 700; }
dl.facts { display: grid; grid-template-columns: max-content 1fr max-content 1fr; gap: .2rem 1.2rem;
           margin: .6rem 0 1rem; }
dl.facts dt { color: var(--muted); }
dl.facts dd { margin: 0; font-variant-numeric: tabular-nums; }
figure { margin: 1rem 0 1.6rem; }
figure svg { display: block; width: 100%; height: auto; }
figure svg text { font-family: "DrivecycleSans", "Noto Sans", sans-serif; }
figcaption { color: var(--muted); font-size: .9rem; margin-top: .3rem; }
footer { margin-top: 3rem; color: var(--muted); font-size: .85rem; border-top: 1px solid var(--rule);
         padding-top: .6rem; }
.dc-toolbar { display: flex; flex-wrap: wrap; gap: .3rem; margin: 0 0 .3rem; font-size: .82rem; }
.dc-toolbar button { font: inherit; border: 1px solid var(--rule); background: var(--tint);
                     border-radius: 3px; padding: .05rem .5rem; cursor: pointer; }
.dc-toolbar button[aria-pressed="false"] { opacity: .45; text-decoration: line-through; }
.dc-hint { color: var(--muted); align-self: center; }
.dc-readout { font-size: .85rem; font-variant-numeric: tabular-nums; background: var(--tint);
              padding: .2rem .5rem; margin-top: .2rem; }
figure svg { user-select: none; }
@media print { .dc-toolbar, .dc-readout { display: none; } }
@media print { figure, table { break-inside: avoid; } }
"#;

impl Document {
    /// The complete HTML page.
    pub fn to_html(&self) -> String {
        let mut h = String::with_capacity(256 * 1024);
        let font = base64::engine::general_purpose::STANDARD.encode(crate::FONT_TTF);
        // `write!` into a String cannot fail; the results are ignored for that reason.
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{}</title>\n<style>\n@font-face {{ font-family: \"DrivecycleSans\"; \
             src: url(data:font/ttf;base64,{font}) format(\"truetype\"); }}{CSS}</style>\n\
             </head>\n<body>\n<header>\n<h1>{}</h1>\n",
            escape(&self.title),
            escape(&self.title)
        );
        for p in &self.intro {
            let _ = writeln!(h, "<p>{}</p>", escape(p));
        }
        if !self.sections.is_empty() {
            h.push_str("<nav aria-label=\"contents\"><ol>\n");
            for s in &self.sections {
                let _ = writeln!(
                    h,
                    "<li><a href=\"#{}\">{}</a></li>",
                    anchor(&s.id),
                    escape(&s.heading)
                );
            }
            h.push_str("</ol></nav>\n");
        }
        h.push_str("</header>\n<main>\n");
        for s in &self.sections {
            let _ = writeln!(
                h,
                "<section id=\"{}\">\n<h2>{}</h2>",
                anchor(&s.id),
                escape(&s.heading)
            );
            for b in &s.blocks {
                write_block(&mut h, b);
            }
            h.push_str("</section>\n");
        }
        h.push_str("</main>\n");
        if !self.footer.is_empty() {
            let _ = writeln!(h, "<footer>{}</footer>", escape(&self.footer));
        }
        // Last, so the page is drawn before it runs; inline, so nothing is fetched.
        let _ = write!(h, "<script>\n{INTERACTIVE_JS}</script>\n");
        h.push_str("</body>\n</html>\n");
        h
    }
}

fn write_block(h: &mut String, b: &Block) {
    match b {
        Block::Paragraph(p) => {
            let _ = writeln!(h, "<p>{}</p>", escape(p));
        }
        Block::Note(p) => {
            let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(p));
        }
        Block::Facts(items) => {
            h.push_str("<dl class=\"facts\">\n");
            for (k, v) in items {
                let _ = writeln!(h, "<dt>{}</dt><dd>{}</dd>", escape(k), escape(v));
            }
            h.push_str("</dl>\n");
        }
        Block::Figure { svg, caption } => {
            let (w, _) = svg.size_px();
            let _ = writeln!(h, "<figure style=\"max-width:{w}px\">");
            // The chart's own SVG document, as is: inline SVG needs no namespace juggling.
            h.push_str(svg.as_str().trim());
            let _ = writeln!(
                h,
                "\n<figcaption>{}</figcaption>\n</figure>",
                escape(caption)
            );
        }
        Block::Table(t) => write_table(h, t),
    }
}

fn write_table(h: &mut String, t: &Table) {
    // Wide tables scroll inside their box instead of pushing the page wider than the screen.
    h.push_str("<div class=\"table\"><table>\n");
    if !t.caption.is_empty() {
        let _ = writeln!(h, "<caption>{}</caption>", escape(&t.caption));
    }
    h.push_str("<thead><tr>");
    for c in &t.columns {
        let class = if c.numeric { " class=\"num\"" } else { "" };
        let _ = write!(h, "<th{class}>{}</th>", escape(&c.name));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for row in &t.rows {
        h.push_str("<tr>");
        for (i, cell) in row.iter().enumerate() {
            let mut classes = Vec::new();
            if t.columns.get(i).is_some_and(|c| c.numeric) {
                classes.push("num");
            }
            match cell.mark {
                Mark::Plain => {}
                Mark::Good => classes.push("good"),
                Mark::Bad => classes.push("bad"),
                Mark::Strong => classes.push("strong"),
            }
            if classes.is_empty() {
                let _ = write!(h, "<td>{}</td>", escape(&cell.text));
            } else {
                let _ = write!(
                    h,
                    "<td class=\"{}\">{}</td>",
                    classes.join(" "),
                    escape(&cell.text)
                );
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table></div>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_everywhere() {
        let doc = Document {
            title: "a <b> & \"c\"".into(),
            intro: vec!["x < y".into()],
            sections: vec![Section {
                id: "Sim Summary!".into(),
                heading: "<script>".into(),
                blocks: vec![Block::Table(Table {
                    caption: "t&t".into(),
                    columns: vec![Column::text("k"), Column::num("v")],
                    rows: vec![vec![Cell::new("<i>"), Cell::marked("1", Mark::Bad)]],
                })],
            }],
            footer: String::new(),
        };
        let html = doc.to_html();
        assert!(html.contains("<h1>a &lt;b&gt; &amp; &quot;c&quot;</h1>"));
        assert!(html.contains("<p>x &lt; y</p>"));
        assert!(html.contains("<section id=\"sim-summary-\">"));
        assert!(html.contains("<h2>&lt;script&gt;</h2>"));
        // The heading is text; the only script is the page's own.
        assert_eq!(html.matches("<script").count(), 1);
        assert!(html.contains("&lt;script&gt;"));
        assert!(html.contains("<td>&lt;i&gt;</td><td class=\"num bad\">1</td>"));
        assert!(html.contains("<caption>t&amp;t</caption>"));
    }

    #[test]
    fn page_is_self_contained() {
        let html = Document {
            title: "r".into(),
            ..Document::default()
        }
        .to_html();
        // No external resource of any kind: the font comes as a data URI.
        for bad in [
            "http://",
            "https://",
            "<link",
            "<script src",
            "src=\"",
            "fetch(",
            "XMLHttpRequest",
        ] {
            assert!(!html.contains(bad), "found {bad}");
        }
        // One inline script, ours, with its licence.
        assert_eq!(html.matches("<script>").count(), 1);
        assert!(html.contains("MIT OR Apache-2.0"));
        assert!(
            html.contains("url(data:font/ttf;base64,AAEAAA"),
            "TrueType magic 00 01 00 00"
        );
    }
}
