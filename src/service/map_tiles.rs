//! `--map-tiles URL`: a tile server's URL template for the web page's map, and the origin
//! its Content-Security-Policy lets images come from. Without it the map draws vector
//! layers only, and the page loads nothing from anywhere but this server.

use std::fmt;
use std::str::FromStr;

/// A checked `http(s)://host[:port]/...{z}...{x}...{y}...` template (Leaflet's
/// `L.tileLayer` syntax; `{s}` as the host's first label means Leaflet's subdomains).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapTiles {
    template: String,
    /// The CSP source the tiles come from: `https://tiles.example`, `https://*.example`.
    origin: String,
}

impl MapTiles {
    pub fn template(&self) -> &str {
        &self.template
    }

    /// The origin as a CSP source expression.
    pub fn origin(&self) -> &str {
        &self.origin
    }
}

impl fmt::Display for MapTiles {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.template)
    }
}

impl FromStr for MapTiles {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("--map-tiles `{text}`: {why}");
        // The template goes into a CSP header and an HTML attribute: only the characters
        // a URL template needs, none that could end either (`;`, `,`, quotes, spaces).
        let allowed = |c: char| c.is_ascii_alphanumeric() || "-._~:/?#[]@!$&()*+=%{}".contains(c);
        if !text.chars().all(allowed) {
            return Err(bad(
                "has a character a tile URL template does not need (spaces, quotes, `;`, `,`)",
            ));
        }
        let (scheme, rest) = text
            .split_once("://")
            .ok_or_else(|| bad("is not an http:// or https:// URL"))?;
        if scheme != "http" && scheme != "https" {
            return Err(bad("is not an http:// or https:// URL"));
        }
        let authority = rest.split(['/', '?', '#']).next().unwrap_or("");
        if authority.is_empty() || authority.contains('@') {
            return Err(bad("has no host (or has credentials in it)"));
        }
        let host = match authority.strip_prefix("{s}.") {
            Some(rest) => format!("*.{rest}"),
            None => authority.to_owned(),
        };
        if host.contains(['{', '}']) || host.starts_with('.') || host.ends_with('.') {
            return Err(bad(
                "only `{s}.` as the host's first label may be a placeholder",
            ));
        }
        for placeholder in ["{z}", "{x}", "{y}"] {
            if !rest.contains(placeholder) {
                return Err(bad(&format!("has no {placeholder} placeholder")));
            }
        }
        Ok(MapTiles {
            template: text.to_owned(),
            origin: format!("{scheme}://{host}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_template_gives_its_origin() {
        let tiles: MapTiles = "https://tile.openstreetmap.org/{z}/{x}/{y}.png"
            .parse()
            .unwrap();
        assert_eq!(tiles.origin(), "https://tile.openstreetmap.org");
        let sub: MapTiles = "http://{s}.tiles.local:8081/t/{z}/{x}/{y}.png?k=1"
            .parse()
            .unwrap();
        assert_eq!(sub.origin(), "http://*.tiles.local:8081");
    }

    #[test]
    fn a_bad_template_is_refused() {
        for bad in [
            "tile.openstreetmap.org/{z}/{x}/{y}.png",
            "ftp://t.example/{z}/{x}/{y}",
            "https:///{z}/{x}/{y}",
            "https://t.example/{z}/{x}.png",
            "https://t.example/{z}/{x}/{y}.png; script-src *",
            "https://t.example/{z}/{x}/{y}\".png",
            "https://user@t.example/{z}/{x}/{y}",
            "https://t.{s}.example/{z}/{x}/{y}",
        ] {
            assert!(bad.parse::<MapTiles>().is_err(), "{bad}");
        }
    }
}
