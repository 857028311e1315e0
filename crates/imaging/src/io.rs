//! File formats: sphere lists and ground truth as CSV, images as PNG, id buffers as 24-bit RGB
//! PNG (value = id + 1, 0 = background), detections as CSV.
//!
//! Sphere CSV: a header naming the columns `x_m,y_m,z_m,radius_m,id` (any order; extra columns
//! are ignored), one sphere per line, SI units; blank lines and lines starting with `#` are
//! skipped.
//!
//! The CSV read here is a minimal one, the files this crate writes and what a spreadsheet or
//! `pandas.to_csv(index=False)` writes from numbers: fields separated by commas and trimmed of
//! spaces, no quoting. Errors name the source, the line (1-based, counting every line) and the
//! field.

use std::io::Write;
use std::path::Path;

use image::{GrayImage, Rgb, RgbImage};

use crate::counter::Detection;
use crate::error::{Error, Result};
use crate::geometry::{SizeClass, Sphere};
use crate::render::{IdBuffer, NO_ID};
use crate::validate::TruthParticle;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.display().to_string(), source }
}

fn img_err(path: &Path) -> impl FnOnce(image::ImageError) -> Error + '_ {
    move |source| Error::Image { path: path.display().to_string(), source }
}

/// A CSV text split into its header (1-based line number, column names) and its data rows
/// (1-based line number, fields).
type CsvLines<'a> = ((usize, Vec<&'a str>), Vec<(usize, Vec<&'a str>)>);

/// Data lines of a CSV text with their 1-based line numbers, and the header's column names.
fn csv_lines<'a>(text: &'a str, source_name: &str) -> Result<CsvLines<'a>> {
    let mut lines =
        text.lines().enumerate().map(|(k, l)| (k + 1, l.trim())).filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((at, header)) = lines.next() else {
        return Err(Error::Csv { source_name: source_name.into(), line: 0, message: "no header".into() });
    };
    let header = (at, header.split(',').map(str::trim).collect());
    let rows = lines.map(|(k, l)| (k, l.split(',').map(str::trim).collect())).collect();
    Ok((header, rows))
}

fn column(header: &(usize, Vec<&str>), name: &str, source_name: &str) -> Result<usize> {
    let (line, header) = header;
    header.iter().position(|h| *h == name).ok_or_else(|| Error::Csv {
        source_name: source_name.into(),
        line: *line,
        message: format!("header lacks column `{name}` (has {})", header.join(",")),
    })
}

fn field<T: std::str::FromStr>(row: &[&str], col: usize, name: &str, line: usize, source_name: &str) -> Result<T> {
    let text = row.get(col).copied().unwrap_or("");
    text.parse().map_err(|_| Error::Csv {
        source_name: source_name.into(),
        line,
        message: format!("{name} = `{text}` is not a number"),
    })
}

/// Parses a sphere CSV (see the module doc); `source_name` appears in error messages.
pub fn parse_spheres_csv(text: &str, source_name: &str) -> Result<Vec<Sphere>> {
    let (header, rows) = csv_lines(text, source_name)?;
    let cols: Vec<usize> = ["x_m", "y_m", "z_m", "radius_m", "id"]
        .iter()
        .map(|n| column(&header, n, source_name))
        .collect::<Result<_>>()?;
    rows.iter()
        .map(|(line, row)| {
            let f = |k: usize, n: &str| field::<f64>(row, cols[k], n, *line, source_name);
            let s = Sphere {
                center: [f(0, "x_m")?, f(1, "y_m")?, f(2, "z_m")?],
                radius: f(3, "radius_m")?,
                id: field(row, cols[4], "id", *line, source_name)?,
            };
            s.check()?;
            Ok(s)
        })
        .collect()
}

/// Reads a sphere CSV file.
pub fn read_spheres_csv(path: &Path) -> Result<Vec<Sphere>> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    parse_spheres_csv(&text, &path.display().to_string())
}

/// Writes spheres in the format [`parse_spheres_csv`] reads.
pub fn write_spheres_csv(mut w: impl Write, spheres: &[Sphere]) -> std::io::Result<()> {
    writeln!(w, "x_m,y_m,z_m,radius_m,id")?;
    for s in spheres {
        writeln!(w, "{},{},{},{},{}", s.center[0], s.center[1], s.center[2], s.radius, s.id)?;
    }
    Ok(())
}

/// Writes spheres like [`write_spheres_csv`], coordinates and radii rounded to 0.1 µm (seven
/// decimals in metres): compact files, e.g. test fixtures, at a precision far below a pixel.
pub fn write_spheres_csv_compact(mut w: impl Write, spheres: &[Sphere]) -> std::io::Result<()> {
    writeln!(w, "x_m,y_m,z_m,radius_m,id")?;
    for s in spheres {
        writeln!(w, "{:.7},{:.7},{:.7},{:.7},{}", s.center[0], s.center[1], s.center[2], s.radius, s.id)?;
    }
    Ok(())
}

/// Saves a grey image as PNG.
pub fn save_png_gray(path: &Path, img: &GrayImage) -> Result<()> {
    img.save(path).map_err(img_err(path))
}

/// Saves an RGB image as PNG.
pub fn save_png_rgb(path: &Path, img: &RgbImage) -> Result<()> {
    img.save(path).map_err(img_err(path))
}

/// Loads any image and converts it to 8-bit grey.
pub fn load_gray(path: &Path) -> Result<GrayImage> {
    Ok(image::open(path).map_err(img_err(path))?.into_luma8())
}

/// Saves an id buffer as a 24-bit RGB PNG holding id + 1 (big-endian, 0 = background).
pub fn save_ids_png(path: &Path, ids: &IdBuffer) -> Result<()> {
    let mut img = RgbImage::new(ids.width(), ids.height());
    for (k, p) in img.pixels_mut().enumerate() {
        let id = ids.as_slice()[k];
        let v = if id == NO_ID { 0 } else { id + 1 };
        if v >= 1 << 24 {
            return Err(Error::InvalidParameter {
                field: "id",
                value: id as f64,
                reason: "must be below 2^24 - 1 to fit the id PNG",
            });
        }
        *p = Rgb([(v >> 16) as u8, (v >> 8) as u8, v as u8]);
    }
    img.save(path).map_err(img_err(path))
}

/// Loads an id buffer written by [`save_ids_png`].
/// Anything but an 8-bit RGB image (what [`save_ids_png`] writes) is refused: a grey or RGBA
/// image converted to RGB would decode into ids of spheres that do not exist.
pub fn load_ids_png(path: &Path) -> Result<IdBuffer> {
    let img = image::open(path).map_err(img_err(path))?;
    if img.color() != image::ColorType::Rgb8 {
        return Err(Error::Format {
            path: path.display().to_string(),
            message: format!("an id buffer must be an 8-bit RGB PNG (as render --ids writes), not {:?}", img.color()),
        });
    }
    let img = img.into_rgb8();
    let ids = img
        .pixels()
        .map(|p| {
            let v = (u32::from(p[0]) << 16) | (u32::from(p[1]) << 8) | u32::from(p[2]);
            if v == 0 { NO_ID } else { v - 1 }
        })
        .collect();
    Ok(IdBuffer::from_vec(img.width(), img.height(), ids).expect("w*h pixels"))
}

/// Writes detections: `x_px,y_px,class,score_small,score_large`.
pub fn write_detections_csv(mut w: impl Write, detections: &[Detection]) -> std::io::Result<()> {
    writeln!(w, "x_px,y_px,class,score_small,score_large")?;
    for d in detections {
        writeln!(w, "{:.2},{:.2},{},{:.5},{:.5}", d.x, d.y, d.class.as_str(), d.score_small, d.score_large)?;
    }
    Ok(())
}

/// Writes the visible ground truth: `id,x_px,y_px,radius_px,class`.
pub fn write_truth_csv(mut w: impl Write, truth: &[TruthParticle]) -> std::io::Result<()> {
    writeln!(w, "id,x_px,y_px,radius_px,class")?;
    for t in truth {
        writeln!(w, "{},{:.4},{:.4},{:.4},{}", t.id, t.x, t.y, t.radius_px, t.class.as_str())?;
    }
    Ok(())
}

/// Parses the ground truth written by [`write_truth_csv`].
pub fn parse_truth_csv(text: &str, source_name: &str) -> Result<Vec<TruthParticle>> {
    let (header, rows) = csv_lines(text, source_name)?;
    let cols: Vec<usize> = ["id", "x_px", "y_px", "radius_px", "class"]
        .iter()
        .map(|n| column(&header, n, source_name))
        .collect::<Result<_>>()?;
    rows.iter()
        .map(|(line, row)| {
            let class = match row.get(cols[4]).copied() {
                Some("small") => SizeClass::Small,
                Some("large") => SizeClass::Large,
                other => {
                    return Err(Error::Csv {
                        source_name: source_name.into(),
                        line: *line,
                        message: format!("class = `{}` is neither small nor large", other.unwrap_or("")),
                    });
                }
            };
            Ok(TruthParticle {
                id: field(row, cols[0], "id", *line, source_name)?,
                x: field(row, cols[1], "x_px", *line, source_name)?,
                y: field(row, cols[2], "y_px", *line, source_name)?,
                radius_px: field(row, cols[3], "radius_px", *line, source_name)?,
                class,
            })
        })
        .collect()
}

/// Reads a ground-truth CSV file.
pub fn read_truth_csv(path: &Path) -> Result<Vec<TruthParticle>> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    parse_truth_csv(&text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spheres_are_read_in_any_column_order_with_comments_and_extra_columns() {
        let text = "# a packing\n\n id , radius_m,z_m,y_m,x_m,species\n3,0.001,0.5,0.25,0.125,large\n# end\n7,0.0005,1,2,3,small\n";
        let s = parse_spheres_csv(text, "t.csv").unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].id, s[0].center, s[0].radius), (3, [0.125, 0.25, 0.5], 0.001));
        assert_eq!((s[1].id, s[1].center, s[1].radius), (7, [3.0, 2.0, 1.0], 0.0005));
    }

    #[test]
    fn what_is_written_is_read_back() {
        let spheres = vec![
            Sphere { center: [0.1, 0.2, 0.3], radius: 0.00119, id: 0 },
            Sphere { center: [1e-3, 2.5e-2, 7.0], radius: 0.000595, id: 41 },
        ];
        let mut text = Vec::new();
        write_spheres_csv(&mut text, &spheres).unwrap();
        let back = parse_spheres_csv(std::str::from_utf8(&text).unwrap(), "mem").unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in spheres.iter().zip(&back) {
            assert_eq!((a.center, a.radius, a.id), (b.center, b.radius, b.id));
        }
        let truth = vec![TruthParticle { id: 5, x: 10.25, y: 3.5, radius_px: 20.0, class: SizeClass::Large }];
        let mut text = Vec::new();
        write_truth_csv(&mut text, &truth).unwrap();
        let back = parse_truth_csv(std::str::from_utf8(&text).unwrap(), "mem").unwrap();
        assert_eq!((back[0].id, back[0].x, back[0].y, back[0].radius_px), (5, 10.25, 3.5, 20.0));
        assert_eq!(back[0].class, SizeClass::Large);
    }

    #[test]
    fn errors_name_the_source_the_line_and_the_field() {
        let message = |text: &str| parse_spheres_csv(text, "s.csv").unwrap_err().to_string();
        let e = message("# header below\nx_m,y_m,z_m,radius_m\n");
        assert!(e.contains("s.csv") && e.contains("line 2") && e.contains("`id`"), "{e}");
        let e = message("x_m,y_m,z_m,radius_m,id\n0,0,0,0.001,1\n0,abc,0,0.001,2\n");
        assert!(e.contains("line 3") && e.contains("y_m = `abc`"), "{e}");
        // A row with a field missing names the field.
        let e = message("x_m,y_m,z_m,radius_m,id\n0,0,0,0.001\n");
        assert!(e.contains("line 2") && e.contains("id = ``"), "{e}");
        assert!(message("").contains("no header"));
        let e = parse_truth_csv("id,x_px,y_px,radius_px,class\n1,2,3,4,medium\n", "t.csv").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("medium"), "{e}");
    }
}
