//! Heat maps: coloured cells on a rectilinear grid (continuous viridis with a colour bar,
//! or categorical with a legend), with paths, markers and labelled points drawn on top.
//! Built on the pieces of [`super::plot`].

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::plot::*;
use super::style::viridis;

fn check_grid(name: &str, g: &[f64], names: &[String]) -> Result<(), Fail> {
    if g.len() < 2 {
        return data_err(format!(
            "heatmap {name} grid needs at least 2 points, got {}",
            g.len()
        ));
    }
    if let Some(i) = g.iter().position(|v| !v.is_finite()) {
        return data_err(format!("heatmap {name}[{i}] is not finite ({})", g[i]));
    }
    if let Some(i) = g.windows(2).position(|w| w[1] <= w[0]) {
        return data_err(format!(
            "heatmap {name} grid must be strictly ascending: {name}[{i}] = {} >= {name}[{}] = {}",
            g[i],
            i + 1,
            g[i + 1]
        ));
    }
    if !names.is_empty() && names.len() != g.len() {
        return data_err(format!(
            "heatmap {name}_names has {} entries, expected {name}.len() = {}",
            names.len(),
            g.len()
        ));
    }
    Ok(())
}

/// Reject heatmap data that cannot be drawn.
fn check_heatmap(m: &Heatmap) -> Result<(), Fail> {
    check_size("heatmap", m.width, m.height)?;
    check_grid("x", &m.x, &m.x_names)?;
    check_grid("y", &m.y, &m.y_names)?;
    let (nx, ny) = (m.x.len(), m.y.len());
    if Some(m.values.len()) != nx.checked_mul(ny) {
        return data_err(format!(
            "heatmap values has {} entries, expected x.len() * y.len() = {nx} * {ny}",
            m.values.len()
        ));
    }
    let bad = |v: &f64| {
        !v.is_finite() || (!m.categories.is_empty() && !m.categories.iter().any(|c| c.value == *v))
    };
    if let Some(i) = m.values.iter().position(bad) {
        let rule = if m.categories.is_empty() {
            "not finite"
        } else {
            "not a category's value"
        };
        return data_err(format!(
            "heatmap value at ix = {}, iy = {} is {rule} ({})",
            i % nx,
            i / nx,
            m.values[i]
        ));
    }
    for (i, s) in m.paths.iter().enumerate() {
        check_series("path", i, s)?;
    }
    if let Some((i, mk)) = m
        .markers
        .iter()
        .enumerate()
        .find(|(_, k)| !k.x.is_finite() || !k.y.is_finite())
    {
        return data_err(format!(
            "marker {i} ('{}') is not finite ({}, {})",
            mk.label, mk.x, mk.y
        ));
    }
    Ok(())
}

/// Cell edges around ascending centres (midpoints, ends mirrored).
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut e = vec![c[0] - 0.5 * (c[1] - c[0])];
    e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

/// The colour scale of a continuous map: the values the colours stand for (log10 on a
/// log scale) and their range.
fn color_scale(m: &Heatmap) -> Result<(Vec<f64>, (f64, f64)), Fail> {
    let v = if m.log_color {
        let Some(floor) = m
            .values
            .iter()
            .copied()
            .filter(|v| *v > 0.0)
            .min_by(f64::total_cmp)
        else {
            return data_err("log colour scale: heatmap has no positive values");
        };
        m.values.iter().map(|v| v.max(floor).log10()).collect()
    } else {
        m.values.clone()
    };
    let (lo, hi) = min_max(v.iter().copied()).unwrap_or((0.0, 1.0));
    let (lo, hi) = if m.log_color {
        // The data range (a single value opened to a decade); the bar's ticks label it.
        let (a, b) = log_range(10f64.powf(lo), 10f64.powf(hi), 0.0);
        (a.log10(), b.log10())
    } else if hi - lo <= lo.abs().max(hi.abs()) * 1e-9 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    };
    check_span("colour", lo, hi)?;
    Ok((v, (lo, hi)))
}

/// The cells' colours: their category's, or viridis over the data range.
fn cell_colors(m: &Heatmap) -> Result<(Vec<RGBColor>, (f64, f64)), Fail> {
    if !m.categories.is_empty() {
        let of = |v: &f64| {
            m.categories
                .iter()
                .find(|c| c.value == *v)
                .map_or(WHITE, |c| rgb(c.color))
        };
        return Ok((m.values.iter().map(of).collect(), (0.0, 1.0)));
    }
    let (v, (lo, hi)) = color_scale(m)?;
    Ok((
        v.iter()
            .map(|v| rgb(viridis((v - lo) / (hi - lo))))
            .collect(),
        (lo, hi),
    ))
}

/// An axis over the cell edges: named at the centres, or plotters' key points.
fn grid_axis(c: &[f64], e: &[f64], names: &[String], n: usize) -> Axis {
    let (lo, hi) = (e[0], e[e.len() - 1]);
    if names.is_empty() {
        Axis::linear(lo, hi, n)
    } else {
        Axis::named(lo, hi, c.to_vec(), names.to_vec())
    }
}

pub(super) fn heatmap_png(m: &Heatmap) -> Result<Vec<u8>, Fail> {
    check_heatmap(m)?;
    let (colors, crange) = cell_colors(m)?;
    let (ex, ey) = (edges(&m.x), edges(&m.y));
    check_span("x", ex[0], ex[m.x.len()])?;
    check_span("y", ey[0], ey[m.y.len()])?;
    render(m.width, m.height, |root| {
        let body = titled(root, &m.title)?;
        let (bw, bh) = body.dim_in_pixel();
        let (main, side) = body.split_horizontally(bw as i32 - side_width(&body, m, crange)?);
        let x = grid_axis(&m.x, &ex, &m.x_names, (f64::from(bw) / rp(110.0)) as usize);
        let y = grid_axis(&m.y, &ey, &m.y_names, (f64::from(bh) / rp(70.0)) as usize);
        let left = y_room(&main, &y, &m.y_label)?;
        let bottom = x_room(&main, &m.x_label)?;
        let mut chart = build(&main, (x.clone(), y.clone()), (left, bottom, rpi(12.0)))?;
        let nx = m.x.len();
        chart.draw_series(colors.iter().enumerate().map(|(i, c)| {
            let (ix, iy) = (i % nx, i / nx);
            Rectangle::new([(ex[ix], ey[iy]), (ex[ix + 1], ey[iy + 1])], c.filled())
        }))?;
        mesh(&mut chart, &m.x_label, &m.y_label, false)?;
        if !m.categories.is_empty() {
            cell_borders(&mut chart, (&ex, &ey))?;
        }
        overlays(&mut chart, m, (&ex, &ey))?;
        if m.categories.is_empty() {
            color_bar(&side, m, bottom, crange)
        } else {
            category_legend(&side, m)
        }
    })
}

/// White lines between the cells of a categorical map.
fn cell_borders(chart: &mut Chart, (ex, ey): (&[f64], &[f64])) -> Result<(), Fail> {
    let (x0, x1, y0, y1) = (ex[0], ex[ex.len() - 1], ey[0], ey[ey.len() - 1]);
    let st = stroke(WHITE, 2.0);
    let inner = |e: &[f64]| e[1..e.len() - 1].to_vec();
    chart.draw_series(
        inner(ex)
            .into_iter()
            .map(|x| PathElement::new(vec![(x, y0), (x, y1)], st)),
    )?;
    chart.draw_series(
        inner(ey)
            .into_iter()
            .map(|y| PathElement::new(vec![(x0, y), (x1, y)], st)),
    )?;
    Ok(())
}

/// The legend naming the categories of a categorical map, beside it (on an empty chart:
/// plotters draws legends inside a chart's plotting area).
fn category_legend(side: &Area, m: &Heatmap) -> Result<(), Fail> {
    let mut host = ChartBuilder::on(side)
        .margin_top(rpi(12.0))
        .build_cartesian_2d(Axis::blank(), Axis::blank())?;
    for c in &m.categories {
        let fill = rgb(c.color).filled();
        let (w, h) = (rpi(32.0), rpi(9.0));
        host.draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
            .label(c.label.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - h), (x + w, y + h)], fill));
    }
    draw_legend(&mut host, (rpi(BAR_GAP), 0))
}

/// The part of the polyline `pts` inside `[x0, x1] x [y0, y1]`, as runs (Liang-Barsky;
/// plotters does not clip series to the plotting area).
pub(super) fn clip(
    pts: &[(f64, f64)],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    for s in pts.windows(2) {
        let (a, b) = (s[0], s[1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let inside = [
            (-dx, a.0 - x0),
            (dx, x1 - a.0),
            (-dy, a.1 - y0),
            (dy, y1 - a.1),
        ]
        .iter()
        .all(|&(p, q)| {
            if p == 0.0 {
                return q >= 0.0;
            }
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r)
            } else {
                t1 = t1.min(r)
            }
            t0 <= t1
        });
        if !inside {
            continue;
        }
        let (p, q) = (
            (a.0 + t0 * dx, a.1 + t0 * dy),
            (a.0 + t1 * dx, a.1 + t1 * dy),
        );
        match out.last_mut() {
            Some(run) if t0 == 0.0 && run.last() == Some(&p) => run.push(q),
            _ => out.push(vec![p, q]),
        }
    }
    if pts.len() == 1 {
        let p = pts[0];
        if p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1 {
            out.push(vec![p]);
        }
    }
    out
}

/// Weight of a marker (a point drawn on its own, a labelled point or its label) against
/// one sample of a line, for the legend rule: the legend covers a marker only when every
/// position covers more line than that.
const MARK_WEIGHT: usize = 50;

/// Paths (clipped, with a white casing), labelled points and the paths' legend.
fn overlays<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    m: &Heatmap,
    (ex, ey): (&[f64], &[f64]),
) -> Result<(), Fail> {
    let win = (ex[0], ex[ex.len() - 1], ey[0], ey[ey.len() - 1]);
    let inside = |p: &&(f64, f64)| p.0 >= win.0 && p.0 <= win.1 && p.1 >= win.2 && p.1 <= win.3;
    let mut lines: Vec<(i32, i32)> = Vec::new();
    let mut marks_px: Vec<(i32, i32)> = Vec::new();
    for p in &m.paths {
        let runs = clip(&p.points, win);
        let marks: Vec<(f64, f64)> = p.points.iter().filter(inside).copied().collect();
        draw_series(chart, p, &runs, &marks, true)?;
        if p.style.line != LineStyle::None {
            lines.extend(pixels(chart, &runs, true));
        }
        if p.style.marker != MarkerShape::None {
            marks_px.extend(pixels(chart, &[marks], false));
        }
    }
    let shown: Vec<&Marker> = m.markers.iter().filter(|k| inside(&&(k.x, k.y))).collect();
    // Every target first, so that no label is placed over a later target.
    for mk in &shown {
        marks_px.push(point_target(chart, mk)?);
    }
    let mut placed: Vec<LabelBox> = Vec::new();
    for mk in &shown {
        let avoid: Vec<(i32, i32)> = marks_px.iter().chain(&lines).copied().collect();
        if let Some(b) = point_label(chart, mk, &placed, &avoid)? {
            placed.push(b);
        }
    }
    for ((bx, by), (bw, bh)) in &placed {
        for i in 0..=4 {
            for j in 0..=2 {
                marks_px.push((bx + bw * i / 4, by + bh * j / 2));
            }
        }
    }
    let names: Vec<&str> = m
        .paths
        .iter()
        .map(|s| s.name.as_str())
        .filter(|n| !n.is_empty())
        .collect();
    if let (Some(size), true) = (legend_size(&names)?, m.categories.is_empty()) {
        let (w, h) = chart.plotting_area().dim_in_pixel();
        let weighted: Vec<((i32, i32), usize)> = marks_px
            .iter()
            .map(|p| (*p, MARK_WEIGHT))
            .chain(lines.iter().map(|p| (*p, 1)))
            .collect();
        let (at, _) = legend_spot((w as i32, h as i32), size, &weighted);
        draw_legend(chart, at)?;
    }
    Ok(())
}

/// A labelled point's target (black and white rings); returns its plotting-area px.
fn point_target(chart: &mut Chart, mk: &Marker) -> Result<(i32, i32), Fail> {
    let target = EmptyElement::at((mk.x, mk.y))
        + Circle::new((0, 0), rpu(8.0), INK.filled())
        + Circle::new((0, 0), rpu(5.5), WHITE.filled())
        + Circle::new((0, 0), rpu(2.0), INK.filled());
    chart.draw_series(std::iter::once(target))?;
    Ok(plot_px(chart, &(mk.x, mk.y)))
}

/// A point's label in a box, placed by [`place_label`] (label placement is not in
/// plotters); returns the box.
fn point_label(
    chart: &mut Chart,
    mk: &Marker,
    placed: &[LabelBox],
    avoid: &[(i32, i32)],
) -> Result<Option<LabelBox>, Fail> {
    if mk.label.is_empty() {
        return Ok(None);
    }
    let area = chart.plotting_area().strip_coord_spec();
    let at = plot_px(chart, &(mk.x, mk.y));
    let style = font(TICK_LABEL_PX, false);
    let (tw, th) = area.estimate_text_size(&mk.label, &style)?;
    let (pad, off) = (rpi(4.0), rpi(11.0));
    let (bw, bh) = (tw as i32 + 2 * pad, th as i32 + 2 * pad);
    let (w, h) = area.dim_in_pixel();
    let (bx, by) = place_label(at, (bw, bh), off, (w as i32, h as i32), placed, avoid);
    area.draw(&Rectangle::new(
        [(bx, by), (bx + bw, by + bh)],
        WHITE.mix(0.85).filled(),
    ))?;
    let anchor = style.pos(Pos::new(HPos::Left, VPos::Center));
    area.draw_text(
        &mk.label,
        &anchor,
        (bx + pad, by + bh / 2 + center_fix(&style)),
    )?;
    Ok(Some(((bx, by), (bw, bh))))
}

const BAR_GAP: f64 = 22.0;
const BAR_W: f64 = 24.0;

/// Width (render px) of the colour bar with its labels, or of a categorical map's legend.
fn side_width(area: &Area, m: &Heatmap, range: (f64, f64)) -> Result<i32, Fail> {
    if !m.categories.is_empty() {
        let names: Vec<&str> = m.categories.iter().map(|c| c.label.as_str()).collect();
        let (w, _) = legend_size(&names)?.unwrap_or((0, 0));
        return Ok(w + rpi(BAR_GAP + 10.0));
    }
    let right = y_room(area, &bar_axis(m, range), &m.color_label)?;
    Ok(rpi(BAR_GAP + BAR_W + 10.0) + right)
}

/// The colour bar's axis over the colour range `(lo, hi)` (log10 values on a log scale).
fn bar_axis(m: &Heatmap, (lo, hi): (f64, f64)) -> Axis {
    if m.log_color {
        Axis::log(10f64.powf(lo), 10f64.powf(hi), 8)
    } else {
        Axis::linear(lo, hi, 8)
    }
}

/// The colour bar of a continuous map on `side`: 256 steps of viridis over its axis,
/// linear or logarithmic.
fn color_bar(side: &Area, m: &Heatmap, bottom: i32, (lo, hi): (f64, f64)) -> Result<(), Fail> {
    let y = bar_axis(m, (lo, hi));
    let right = y_room(side, &y, &m.color_label)?;
    let mut cb = ChartBuilder::on(side)
        .margin_top(rpi(12.0))
        .margin_left(rpi(BAR_GAP))
        .margin_right(rpi(10.0))
        .margin_bottom(rpi(4.0))
        .x_label_area_size(bottom)
        .set_label_area_size(LabelAreaPosition::Right, right)
        .build_cartesian_2d(Axis::blank(), y)?;
    let to_axis = |c: f64| if m.log_color { 10f64.powf(c) } else { c };
    let steps = 256;
    cb.draw_series((0..steps).map(|i| {
        let v = |i: usize| to_axis(lo + (hi - lo) * i as f64 / steps as f64);
        let t = (i as f64 + 0.5) / steps as f64;
        Rectangle::new([(0.0, v(i)), (1.0, v(i + 1))], rgb(viridis(t)).filled())
    }))?;
    mesh(&mut cb, "", &m.color_label, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_midpoints() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
    }

    #[test]
    fn clip_cuts_at_the_window_and_splits_runs() {
        let w = (0.0, 10.0, 0.0, 10.0);
        let r = clip(
            &[(5.0, 5.0), (15.0, 5.0), (15.0, 6.0), (5.0, 6.0), (6.0, 6.0)],
            w,
        );
        assert_eq!(
            r,
            vec![
                vec![(5.0, 5.0), (10.0, 5.0)],
                vec![(10.0, 6.0), (5.0, 6.0), (6.0, 6.0)]
            ]
        );
        assert!(clip(&[(11.0, 0.0), (12.0, 1.0)], w).is_empty());
    }
}
