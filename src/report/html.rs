//! Markdown reports as standalone HTML pages (CommonMark with tables, by `pulldown-cmark`).

use pulldown_cmark::{Event, Options, Parser, html};

/// Style of the report pages: readable width, bordered tables, images scaled to the page.
const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #bbb;padding:3px 7px;font-size:90%}img{max-width:100%}";

/// A complete HTML page titled `title` with the Markdown `md` (tables included) as its body.
/// Raw HTML in `md` (a `<case>` in a path, an error message) is shown as text.
pub fn markdown_to_html(title: &str, md: &str) -> String {
    let events = Parser::new_ext(md, Options::ENABLE_TABLES).map(|e| match e {
        Event::Html(t) | Event::InlineHtml(t) => Event::Text(t),
        e => e,
    });
    let mut body = String::new();
    html::push_html(&mut body, events);
    let title = title.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{title}</title>\n<style>{STYLE}</style></head><body>\n{body}</body></html>\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_has_tables_and_images() {
        let h = markdown_to_html("iksph verify", "# T\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n![f](x/f.png)\n");
        assert!(h.contains("<title>iksph verify</title>"), "{h}");
        assert!(h.contains("<th>a</th>") && h.contains("<td>2</td>"), "{h}");
        assert!(h.contains("<img src=\"x/f.png\" alt=\"f\""), "{h}");
        assert!(h.contains("<h1>T</h1>"), "{h}");
    }

    #[test]
    fn text_is_escaped() {
        let h = markdown_to_html("a < b", "x < y & z in reference/probes/<case>.csv\n");
        assert!(h.contains("<title>a &lt; b</title>") && h.contains("x &lt; y &amp; z"), "{h}");
        assert!(h.contains("probes/&lt;case&gt;.csv"), "{h}");
    }
}
