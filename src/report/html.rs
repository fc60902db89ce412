//! Markdown reports as standalone HTML pages (CommonMark with tables, by `pulldown-cmark`).

use std::collections::HashMap;

use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd, html};

/// Style of the report pages: readable width, bordered tables, images scaled to the page.
const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #bbb;padding:3px 7px;font-size:90%}img{max-width:100%}";

/// The anchor of a heading as GitHub makes it: lower case, letters, digits, `-` and `_` kept,
/// spaces to `-`, the rest dropped; a repeated anchor gets `-1`, `-2`, ... (counted in `used`).
pub fn heading_anchor(text: &str, used: &mut HashMap<String, usize>) -> String {
    let slug: String = text
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect();
    let n = used.entry(slug.clone()).or_insert(0);
    *n += 1;
    if *n == 1 { slug } else { format!("{slug}-{}", *n - 1) }
}

/// A complete HTML page titled `title` with the Markdown `md` (tables included) as its body.
/// Raw HTML in `md` (a `<case>` in a path, an error message) is shown as text. Headings get the
/// anchors of [`heading_anchor`], so `[x](#x)` links work in the page as on GitHub.
pub fn markdown_to_html(title: &str, md: &str) -> String {
    let mut events: Vec<Event> = Parser::new_ext(md, Options::ENABLE_TABLES)
        .map(|e| match e {
            Event::Html(t) | Event::InlineHtml(t) => Event::Text(t),
            e => e,
        })
        .collect();
    let mut used = HashMap::new();
    let mut start = None;
    let mut text = String::new();
    for i in 0..events.len() {
        match &events[i] {
            Event::Start(Tag::Heading { .. }) => {
                start = Some(i);
                text.clear();
            }
            Event::Text(t) | Event::Code(t) if start.is_some() => text.push_str(t),
            Event::End(TagEnd::Heading(_)) => {
                if let Some(Event::Start(Tag::Heading { id, .. })) = start.take().map(|k| &mut events[k])
                    && id.is_none()
                {
                    *id = Some(heading_anchor(&text, &mut used).into());
                }
            }
            _ => {}
        }
    }
    let mut body = String::new();
    html::push_html(&mut body, events.into_iter());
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
        assert!(h.contains("<h1 id=\"t\">T</h1>"), "{h}");
    }

    #[test]
    fn headings_get_the_anchors_that_links_use() {
        let h = markdown_to_html(
            "r",
            "[a](#crack-block) [b](#headline-numbers)\n\n## Headline numbers\n\n## crack-block\n\n### Regular probes\n\n### Regular probes\n\n### User probes user:g (`g.csv`)\n",
        );
        assert!(h.contains("<a href=\"#crack-block\">a</a>"), "{h}");
        assert!(h.contains("<h2 id=\"headline-numbers\">Headline numbers</h2>"), "{h}");
        assert!(h.contains("<h2 id=\"crack-block\">crack-block</h2>"), "{h}");
        assert!(h.contains("<h3 id=\"regular-probes\">") && h.contains("<h3 id=\"regular-probes-1\">"), "{h}");
        assert!(h.contains("<h3 id=\"user-probes-userg-gcsv\">"), "{h}");
    }

    #[test]
    fn text_is_escaped() {
        let h = markdown_to_html("a < b", "x < y & z in reference/probes/<case>.csv\n");
        assert!(h.contains("<title>a &lt; b</title>") && h.contains("x &lt; y &amp; z"), "{h}");
        assert!(h.contains("probes/&lt;case&gt;.csv"), "{h}");
    }
}
