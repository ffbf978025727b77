//! A minimal HTML document builder; everything is inlined so the file can be mailed or archived alone.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use base64::Engine as _;

/// An HTML report under construction.
#[derive(Debug, Default)]
pub struct HtmlReport {
    title: String,
    body: String,
}

/// Escapes text for HTML element content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

impl HtmlReport {
    /// A new report with a page title.
    pub fn new(title: &str) -> Self {
        let mut r = Self { title: title.to_string(), body: String::new() };
        let _ = writeln!(r.body, "<h1>{}</h1>", escape(title));
        r
    }

    /// A section heading.
    pub fn heading(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
        self
    }

    /// A paragraph of plain text.
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
        self
    }

    /// A table with a header row; cells are plain text.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) -> &mut Self {
        self.body.push_str("<table><thead><tr>");
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr></thead><tbody>");
        for row in rows {
            self.body.push_str("<tr>");
            for cell in row {
                let _ = write!(self.body, "<td>{}</td>", escape(cell));
            }
            self.body.push_str("</tr>");
        }
        self.body.push_str("</tbody></table>\n");
        self
    }

    /// An image from encoded PNG bytes, with a caption.
    pub fn png(&mut self, png_bytes: &[u8], caption: &str) -> &mut Self {
        let b64 = base64::engine::general_purpose::STANDARD.encode(png_bytes);
        let _ = writeln!(
            self.body,
            "<figure><img src=\"data:image/png;base64,{b64}\" alt=\"{c}\"><figcaption>{c}</figcaption></figure>",
            c = escape(caption)
        );
        self
    }

    /// An inline SVG document (trusted: produced by this program), with a caption.
    pub fn svg(&mut self, svg: &str, caption: &str) -> &mut Self {
        let start = svg.find("<svg").unwrap_or(0);
        let _ = writeln!(
            self.body,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            &svg[start..],
            escape(caption)
        );
        self
    }

    /// Opens a horizontal row of figures; close it with [`HtmlReport::end_row`].
    pub fn begin_row(&mut self) -> &mut Self {
        self.body.push_str("<div class=\"row\">\n");
        self
    }

    /// Closes a row opened with [`HtmlReport::begin_row`].
    pub fn end_row(&mut self) -> &mut Self {
        self.body.push_str("</div>\n");
        self
    }

    /// The complete HTML document.
    pub fn render(&self) -> String {
        format!(
            "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{}</title><style>{}</style></head>\
             <body>\n{}</body></html>\n",
            escape(&self.title),
            STYLE,
            self.body
        )
    }

    /// Writes the document to `path`, creating parent directories.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::write(path, self.render()).with_context(|| format!("writing {}", path.display()))
    }
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:4px 8px;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}\
figure{display:inline-block;margin:0.5em;vertical-align:top}figure img{max-width:640px}\
figcaption{font-size:0.85em;color:#444}.row{display:flex;flex-wrap:wrap}";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup_in_text_and_tables() {
        let mut r = HtmlReport::new("a <b>");
        r.table(&["x"], &[vec!["<script>".to_string()]]);
        let html = r.render();
        assert!(html.contains("a &lt;b&gt;"));
        assert!(html.contains("&lt;script&gt;"));
        assert!(!html.contains("<script>"));
    }

    #[test]
    fn embeds_png_as_base64() {
        let mut r = HtmlReport::new("t");
        r.png(&[0x89, b'P', b'N', b'G'], "cap");
        assert!(r.render().contains("data:image/png;base64,iVBORw=="));
    }
}
