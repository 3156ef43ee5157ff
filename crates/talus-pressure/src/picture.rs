//! The peak-pressure picture of a contact (as thesis fig. 3.14): the sensors coloured by peak
//! value, the foot axis, the landmarks and the region borders. Viewed from above: plate `x`
//! to the right, plate `y` up. SVG ([`peak_svg`], 3 px per mm, with labels) and PNG
//! ([`peak_png`], 2 px per mm: the borders are drawn where the region of neighbouring pixels
//! changes, so they are the regions the split uses, landmarks as black rings).

use std::fmt::Write;

use crate::Recording;
use crate::contacts::Contact;
use crate::regions::{Landmarks, Regions};

const PX_PER_M: f64 = 3000.0;

/// A colour from dark blue (0) through green and yellow to red (1).
fn rgb(a: f64) -> [u8; 3] {
    let stops = [
        (0.0, [20.0, 30.0, 110.0]),
        (0.33, [30.0, 150.0, 140.0]),
        (0.66, [240.0, 220.0, 40.0]),
        (1.0, [200.0, 20.0, 20.0]),
    ];
    let a = a.clamp(0.0, 1.0);
    let k = stops.iter().rposition(|s| s.0 <= a).unwrap_or(0).min(2);
    let (t0, c0) = stops[k];
    let (t1, c1) = stops[k + 1];
    let f = (a - t0) / (t1 - t0);
    [0, 1, 2].map(|i| (c0[i] + f * (c1[i] - c0[i])).round() as u8)
}

fn colour(a: f64) -> String {
    let c = rgb(a);
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// An RGB raster.
struct Rgb {
    w: usize,
    h: usize,
    data: Vec<u8>,
}

/// The PNG bytes of the panels' rasters side by side (10 px apart; titles are in the SVG).
///
/// # Errors
/// The encoder's (it writes to memory; none expected).
pub fn contacts_png(rec: &Recording, panels: &[Panel]) -> Result<Vec<u8>, png::EncodingError> {
    let rasters: Vec<Rgb> = panels
        .iter()
        .map(|(c, r, _)| peak_rgb(rec, c, *r))
        .collect();
    let w = rasters.iter().map(|r| r.w + 10).sum::<usize>().max(1);
    let h = rasters.iter().map(|r| r.h).max().unwrap_or(1).max(1);
    let mut img = vec![255u8; w * h * 3];
    let mut x = 0;
    for r in &rasters {
        for j in 0..r.h {
            let dst = (j * w + x) * 3;
            img[dst..dst + r.w * 3].copy_from_slice(&r.data[j * r.w * 3..(j + 1) * r.w * 3]);
        }
        x += r.w + 10;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header()?;
        wr.write_image_data(&img)?;
    }
    Ok(out)
}

/// The PNG bytes of one contact's peak image with the `regions` where given (module doc).
///
/// # Errors
/// As [`contacts_png`].
pub fn peak_png(
    rec: &Recording,
    contact: &Contact,
    regions: Option<&Regions>,
) -> Result<Vec<u8>, png::EncodingError> {
    contacts_png(rec, &[(contact, regions, String::new())])
}

fn peak_rgb(rec: &Recording, contact: &Contact, regions: Option<&Regions>) -> Rgb {
    const PX: f64 = 2000.0;
    let [r0, r1, c0, c1] = contact.bbox;
    let margin = 0.015;
    let x0 = r0 as f64 * rec.pitch[0] - margin;
    let y1 = (c1 + 1) as f64 * rec.pitch[1] + margin;
    let w = (((r1 + 1 - r0) as f64 * rec.pitch[0] + 2.0 * margin) * PX).ceil() as usize;
    let h = (((c1 + 1 - c0) as f64 * rec.pitch[1] + 2.0 * margin) * PX).ceil() as usize;
    let at = |i: usize, j: usize| [x0 + (i as f64 + 0.5) / PX, y1 - (j as f64 + 0.5) / PX];
    let peak = contact.peak.iter().copied().fold(0.0, f64::max);
    let mut img = vec![255u8; w * h * 3];
    let seg = |p: [f64; 2]| regions.map(|g| g.segment_of(p).index());
    for j in 0..h {
        for i in 0..w {
            let p = at(i, j);
            let (r, c) = ((p[0] / rec.pitch[0]).floor(), (p[1] / rec.pitch[1]).floor());
            let v = if r < 0.0 || c < 0.0 {
                0.0
            } else {
                contact.peak_at(r as usize, c as usize)
            };
            let mut px = if v > 0.0 { rgb(v / peak) } else { [255; 3] };
            let border = seg(p).is_some_and(|s| {
                (i + 1 < w && seg(at(i + 1, j)) != Some(s))
                    || (j + 1 < h && seg(at(i, j + 1)) != Some(s))
            });
            if border {
                px = [0; 3];
            }
            img[(j * w + i) * 3..(j * w + i) * 3 + 3].copy_from_slice(&px);
        }
    }
    if let Some(g) = regions {
        let lm = g.landmarks;
        for p in [lm.calcaneus, lm.met5, lm.met1, lm.toes] {
            let (ci, cj) = ((p[0] - x0) * PX, (y1 - p[1]) * PX);
            for j in 0..h {
                for i in 0..w {
                    let d = ((i as f64 + 0.5 - ci).powi(2) + (j as f64 + 0.5 - cj).powi(2)).sqrt();
                    if (4.0..=7.0).contains(&d) {
                        img[(j * w + i) * 3..(j * w + i) * 3 + 3].copy_from_slice(&[0; 3]);
                    } else if d < 4.0 {
                        img[(j * w + i) * 3..(j * w + i) * 3 + 3].copy_from_slice(&[255; 3]);
                    }
                }
            }
        }
    }
    Rgb { w, h, data: img }
}

/// One panel of a picture: a contact, its regions where known, a title.
pub type Panel<'a> = (&'a Contact, Option<&'a Regions>, String);

/// The SVG text (unsigned; the caller signs it) of the panels side by side.
pub fn contacts_svg(rec: &Recording, panels: &[Panel]) -> String {
    let mut inner = String::new();
    let (mut x, mut h) = (0.0f64, 0.0f64);
    for (k, (c, r, title)) in panels.iter().enumerate() {
        let (svg, w, ph) = panel_svg(rec, c, *r, title, k);
        let _ = writeln!(inner, r#"<g transform="translate({x:.1} 0)">"#);
        inner.push_str(&svg);
        inner.push_str("</g>\n");
        x += w + 10.0;
        h = h.max(ph);
    }
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{x:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {x:.1} {h:.1}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{inner}</svg>\n"
    )
}

/// The SVG text (unsigned) of one contact's peak image with its `title` and the `regions`
/// (borders and landmarks) where given.
pub fn peak_svg(
    rec: &Recording,
    contact: &Contact,
    regions: Option<&Regions>,
    title: &str,
) -> String {
    contacts_svg(rec, &[(contact, regions, title.to_string())])
}

/// One panel's SVG elements (from its top left corner), its width and height; `k` makes its
/// clip path's id unique.
fn panel_svg(
    rec: &Recording,
    contact: &Contact,
    regions: Option<&Regions>,
    title: &str,
    k: usize,
) -> (String, f64, f64) {
    let [r0, r1, c0, c1] = contact.bbox;
    let margin = 0.02;
    let (x0, x1) = (
        r0 as f64 * rec.pitch[0] - margin,
        (r1 + 1) as f64 * rec.pitch[0] + margin,
    );
    let (y0, y1) = (
        c0 as f64 * rec.pitch[1] - margin,
        (c1 + 1) as f64 * rec.pitch[1] + margin,
    );
    let px = |x: f64| (x - x0) * PX_PER_M;
    let py = |y: f64| (y1 - y) * PX_PER_M + 30.0;
    let (w, h) = ((x1 - x0) * PX_PER_M, (y1 - y0) * PX_PER_M + 60.0);
    let peak = contact.peak.iter().copied().fold(0.0, f64::max);
    let mut s = String::new();
    let _ = writeln!(s, r#"<text x="4" y="16">{}</text>"#, escape(title));
    let _ = writeln!(
        s,
        r#"<defs><clipPath id="box{k}"><rect x="0" y="30" width="{w:.1}" height="{:.1}"/></clipPath></defs>"#,
        h - 60.0
    );
    let (sw, sh) = (rec.pitch[0] * PX_PER_M, rec.pitch[1] * PX_PER_M);
    for r in r0..=r1 {
        for c in c0..=c1 {
            let v = contact.peak_at(r, c);
            if v <= 0.0 {
                continue;
            }
            let x = r as f64 * rec.pitch[0];
            let y = (c + 1) as f64 * rec.pitch[1];
            let _ = writeln!(
                s,
                r#"<rect x="{:.2}" y="{:.2}" width="{sw:.2}" height="{sh:.2}" fill="{}"/>"#,
                px(x),
                py(y),
                colour(v / peak)
            );
        }
    }
    let a = &contact.axis;
    let _ = writeln!(
        s,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black" stroke-dasharray="4 3"/>"#,
        px(a.heel[0]),
        py(a.heel[1]),
        px(a.forefoot[0]),
        py(a.forefoot[1])
    );
    if let Some(reg) = regions {
        let _ = writeln!(
            s,
            r#"<g clip-path="url(#box{k})" stroke="black" stroke-width="2">"#
        );
        for (p, d) in reg.borders() {
            let l = 0.3;
            let _ = writeln!(
                s,
                r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/>"#,
                px(p[0] - l * d[0]),
                py(p[1] - l * d[1]),
                px(p[0] + l * d[0]),
                py(p[1] + l * d[1])
            );
        }
        let _ = writeln!(s, "</g>");
        landmarks(&mut s, &reg.landmarks, &px, &py);
    }
    let _ = writeln!(
        s,
        r#"<text x="4" y="{:.0}">peak {peak:.1} {} ; frames {}-{} ; {}{}</text>"#,
        h - 10.0,
        rec.unit,
        contact.first_frame,
        contact.last_frame,
        contact.side.name(),
        if contact.partial { " ; partial" } else { "" }
    );
    (s, w, h)
}

fn landmarks(s: &mut String, lm: &Landmarks, px: &dyn Fn(f64) -> f64, py: &dyn Fn(f64) -> f64) {
    for (p, name) in [
        (lm.calcaneus, "C"),
        (lm.met5, "M5"),
        (lm.met1, "M1"),
        (lm.toes, "T"),
    ] {
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="white" stroke="black" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-weight="bold">{name}</text>"#,
            px(p[0]),
            py(p[1]),
            px(p[0]) + 7.0,
            py(p[1]) - 7.0
        );
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
