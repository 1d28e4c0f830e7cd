#!/usr/bin/env pvpython
"""The standard picture of a thermogran run, rendered by ParaView (5.11 or later).

    pvpython tools/paraview_render.py RESULT_DIR [-o picture.png] [--time last|SECONDS]
                                      [--size 1600x1000] [--walls-opacity 0.35]

(without a display: `xvfb-run -a pvpython tools/paraview_render.py ...`)

Opens RESULT_DIR/particles.xdmf and RESULT_DIR/walls.xdmf with ParaView's default XDMF
reader and draws the particles as spheres of their radius coloured by `temperature`
(by `radius` when the run had no heat transfer) and the walls, half transparent, coloured
by `wall_temperature` (grey where a wall's temperature is not tracked), each with its own
colour map and labelled colour bar, at the last frame or the frame nearest --time.
"""

import argparse
import os
import sys

from paraview.simple import (
    ColorBy,
    GetActiveViewOrCreate,
    GetColorTransferFunction,
    GetScalarBar,
    Glyph,
    Render,
    SaveScreenshot,
    Show,
    Text,
    Xdmf3ReaderS,
)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("result", help="the run's output directory")
    ap.add_argument("-o", "--output", default=None, help="PNG to write (default RESULT/picture.png)")
    ap.add_argument("--time", default="last", help='"last" or a time in seconds')
    ap.add_argument("--size", default="1600x1000", help="WIDTHxHEIGHT in pixels")
    ap.add_argument("--walls-opacity", type=float, default=0.35)
    a = ap.parse_args()
    out = a.output or os.path.join(a.result, "picture.png")
    width, height = (int(x) for x in a.size.lower().split("x"))

    particles = Xdmf3ReaderS(FileName=[os.path.join(a.result, "particles.xdmf")])
    particles.UpdatePipelineInformation()
    times = list(particles.TimestepValues)
    if not times:
        sys.exit(f"{a.result}/particles.xdmf: no frames")
    t = times[-1] if a.time == "last" else min(times, key=lambda x: abs(x - float(a.time)))

    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [width, height]
    view.ViewTime = t
    if hasattr(view, "UseColorPaletteForBackground"):  # 5.10+: else the palette's grey wins
        view.UseColorPaletteForBackground = 0
    view.Background = [1.0, 1.0, 1.0]
    view.OrientationAxesVisibility = 1

    walls_file = os.path.join(a.result, "walls.xdmf")
    walls = Xdmf3ReaderS(FileName=[walls_file])
    walls.UpdatePipeline(t)
    wd = Show(walls, view)
    wd.Opacity = a.walls_opacity
    if "wall_temperature" in walls.CellData.keys():
        ColorBy(wd, ("CELLS", "wall_temperature"))
        lut = GetColorTransferFunction("wall_temperature")
        lut.ApplyPreset("Cool to Warm", True)
        lut.NanColor = [0.6, 0.6, 0.6]
        wd.RescaleTransferFunctionToDataRange(False, True)
        bar = GetScalarBar(lut, view)
        bar.Title = "wall temperature (K)"
        bar.ComponentTitle = ""
        bar.WindowLocation = "Upper Right Corner"
        bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
        bar.RangeLabelFormat = bar.LabelFormat = "%-#.5g"
        wd.SetScalarBarVisibility(view, True)

    particles.UpdatePipeline(t)
    colour = "temperature" if "temperature" in particles.PointData.keys() else "radius"
    glyph = Glyph(Input=particles, GlyphType="Sphere")
    glyph.ScaleArray = ["POINTS", "radius"]
    glyph.ScaleFactor = 2.0  # the glyph sphere has diameter 1: scaled to 2 r
    glyph.GlyphMode = "All Points"
    glyph.GlyphType.ThetaResolution = 12
    glyph.GlyphType.PhiResolution = 12
    gd = Show(glyph, view)
    ColorBy(gd, ("POINTS", colour))
    lut = GetColorTransferFunction(colour)
    lut.ApplyPreset("Inferno (matplotlib)", True)
    gd.RescaleTransferFunctionToDataRange(False, True)
    bar = GetScalarBar(lut, view)
    bar.Title = "particle temperature (K)" if colour == "temperature" else "radius (m)"
    bar.ComponentTitle = ""
    bar.WindowLocation = "Upper Left Corner"
    bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
    bar.RangeLabelFormat = bar.LabelFormat = "%-#.5g"
    gd.SetScalarBarVisibility(view, True)

    label = Text(Text=f"{os.path.basename(os.path.abspath(a.result))}   t = {t:.4g} s")
    ld = Show(label, view)
    ld.WindowLocation = "Lower Center"
    ld.Color = [0.1, 0.1, 0.1]

    # from the side, a little above, z (the usual gravity axis) up
    cam = view.GetActiveCamera()
    cam.SetFocalPoint(0.0, 0.0, 0.0)
    cam.SetPosition(0.35, -1.0, 0.45)
    cam.SetViewUp(0.0, 0.0, 1.0)
    view.ResetCamera()
    Render(view)
    SaveScreenshot(out, view, ImageResolution=[width, height])
    print(f"wrote {out} (t = {t} s, particles coloured by {colour})")


if __name__ == "__main__":
    main()
