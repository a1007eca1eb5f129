# Draws one frame of a `run --vtk-interval-ms` series with VTK (python3-vtk9), offscreen:
#   xvfb-run -a /usr/bin/python3 docs/tools/vtk_screenshot.py RUN_DIR FRAME OUT.png [F_MAX_N]
# particles as spheres of their radius coloured by speed (0-0.15 m/s), contacts as tubes
# coloured by |F| (0-F_MAX_N), the roller half transparent, the substrate grey.
import sys, glob
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
from vtkmodules.vtkFiltersSources import vtkSphereSource
from vtkmodules.vtkFiltersCore import vtkGlyph3D, vtkTubeFilter
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper, vtkRenderer, vtkRenderWindow, vtkWindowToImageFilter
from vtkmodules.vtkIOImage import vtkPNGWriter
import vtkmodules.vtkRenderingOpenGL2
d, k, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def read(f):
    r = vtkXMLPolyDataReader(); r.SetFileName(f); r.Update(); return r
ren = vtkRenderer(); ren.SetBackground(1, 1, 1)
p = read(f'{d}/vtk/particles_{k:05d}.vtp')
p.GetOutput().GetPointData().SetActiveScalars('radius')
s = vtkSphereSource(); s.SetThetaResolution(16); s.SetPhiResolution(12); s.SetRadius(1.0)
g = vtkGlyph3D(); g.SetInputConnection(p.GetOutputPort()); g.SetSourceConnection(s.GetOutputPort())
g.SetScaleModeToScaleByScalar(); g.SetScaleFactor(1.0); g.SetColorModeToColorByScalar()
m = vtkPolyDataMapper(); m.SetInputConnection(g.GetOutputPort())
m.SetScalarModeToUsePointFieldData(); m.SelectColorArray('speed'); m.SetScalarRange(0, 0.15); m.ScalarVisibilityOn()
a = vtkActor(); a.SetMapper(m); a.GetProperty().SetOpacity(0.3); ren.AddActor(a)
c = read(f'{d}/vtk/contacts_{k:05d}.vtp')
t = vtkTubeFilter(); t.SetInputConnection(c.GetOutputPort()); t.SetRadius(2.5e-6); t.SetNumberOfSides(6)
cm = vtkPolyDataMapper(); cm.SetInputConnection(t.GetOutputPort()); cm.SetScalarModeToUseCellFieldData(); cm.SelectColorArray('force_magnitude')
cm.SetScalarRange(0, float(sys.argv[4]) if len(sys.argv) > 4 else 2e-6)
ca = vtkActor(); ca.SetMapper(cm); ren.AddActor(ca)
r = read(f'{d}/vtk/roller_{k:05d}.vtp')
rm = vtkPolyDataMapper(); rm.SetInputConnection(r.GetOutputPort()); rm.SetScalarModeToUseCellFieldData(); rm.SelectColorArray('stripe'); rm.SetScalarRange(0, 3)
ra = vtkActor(); ra.SetMapper(rm); ra.GetProperty().SetOpacity(0.5); ren.AddActor(ra)
sb = read(f'{d}/vtk/substrate.vtp')
sm = vtkPolyDataMapper(); sm.SetInputConnection(sb.GetOutputPort()); sa = vtkActor(); sa.SetMapper(sm); sa.GetProperty().SetColor(0.6, 0.6, 0.65); ren.AddActor(sa)
w = vtkRenderWindow(); w.SetOffScreenRendering(1); w.AddRenderer(ren); w.SetSize(1200, 600)
cam = ren.GetActiveCamera()
pb = p.GetOutput().GetBounds()
xm = 0.5 * (pb[0] + pb[1])
cam.SetFocalPoint(xm, 0.1e-3, 0.07e-3)
cam.SetPosition(xm + 0.1e-3, -1.1e-3, 0.35e-3); cam.SetViewUp(0, 0, 1); cam.SetViewAngle(30)
ren.ResetCameraClippingRange()
w.Render()
f = vtkWindowToImageFilter(); f.SetInput(w); f.Update()
pw = vtkPNGWriter(); pw.SetFileName(out); pw.SetInputConnection(f.GetOutputPort()); pw.Write()
print('wrote', out)
