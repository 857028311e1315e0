//! Writing one figure: `ID.h5` through granseg-h5 (datasets with units, parameters as
//! attributes) and `ID.png` (the plot drawn by the figures crate, saved with `image`).

use std::path::Path;

use anyhow::{Context, Result};
use granseg_figures::{Attr, FigureOutput};
use granseg_h5::{H5Writer, write_dataset};

/// Write `DIR/ID.h5` and `DIR/ID.png`.
pub fn figure(dir: &Path, id: &str, out: &FigureOutput) -> Result<()> {
    let h5 = dir.join(format!("{id}.h5"));
    let w = H5Writer::create(&h5).with_context(|| format!("creating {}", h5.display()))?;
    let root = w.root();
    root.attr_str("format", "granseg-figure/1")?;
    for (name, value) in &out.attrs {
        match value {
            Attr::Str(s) => root.attr_str(name, s)?,
            Attr::F64(x) => root.attr_f64(name, *x)?,
            Attr::I64(x) => root.attr_i64(name, *x)?,
            Attr::F64s(x) => root.attr_f64s(name, x)?,
        };
    }
    for a in &out.arrays {
        let (group, name) = match a.name.rsplit_once('/') {
            Some((g, n)) => (Some(g), n),
            None => (None, a.name.as_str()),
        };
        let g = match group {
            Some(g) => w.group(g)?,
            None => w.root(),
        };
        write_dataset(&g, name, a).with_context(|| format!("{}: dataset {}", h5.display(), a.name))?;
    }
    drop(root);
    w.finish().with_context(|| format!("writing {}", h5.display()))?;
    let img = granseg_figures::plot::render(&out.plot, id)?;
    let png = dir.join(format!("{id}.png"));
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).with_context(|| format!("encoding {}", png.display()))?;
    crate::write_atomic(&png, bytes.get_ref()).with_context(|| format!("writing {}", png.display()))?;
    Ok(())
}
