#!/usr/bin/env python3
"""Writes the caustic test scenes (pbrt-v3 format) of this folder. Run from anywhere:
`python3 scenes/caustics/make.py`. Each scene isolates one class of light transport that
Veach's MLT exists for; see each file's header comment."""
import math, os

HERE = os.path.dirname(os.path.abspath(__file__))

def prism(cx, cy, r, h, n):
    """A closed n-sided glass prism (faceted cylinder) standing on z = 0: flat facets, no
    shading normals, outward winding."""
    P, I = [], []
    for i in range(n):
        a = 2 * math.pi * i / n
        P.append((cx + r * math.cos(a), cy + r * math.sin(a), 0.0))
    for i in range(n):
        a = 2 * math.pi * i / n
        P.append((cx + r * math.cos(a), cy + r * math.sin(a), h))
    P.append((cx, cy, 0.0)); P.append((cx, cy, h))
    b, t = 2 * n, 2 * n + 1
    for i in range(n):
        j = (i + 1) % n
        I += [i, j, n + j, i, n + j, n + i]      # side facet
        I += [b, j, i]                           # bottom cap (normal -z)
        I += [t, n + i, n + j]                   # top cap (normal +z)
    pts = " ".join(f"{x:.6g} {y:.6g} {z:.6g}" for x, y, z in P)
    idx = " ".join(str(i) for i in I)
    return f'Shape "trianglemesh" "integer indices" [ {idx} ] "point P" [ {pts} ]'

HEADER = """# {title}
# Made for mlt's tests by scenes/caustics/make.py; licence CC0 1.0 (public domain), as the rest
# of this folder.
#
# {what}
LookAt {cam}
Camera "perspective" "float fov" [ {fov} ]
Film "image" "integer xresolution" [ 128 ] "integer yresolution" [ 96 ] "string filename" [ "{name}.exr" ]
Sampler "sobol" "integer pixelsamples" [ 16 ]
PixelFilter "box" "float xwidth" [ 0.5 ] "float ywidth" [ 0.5 ]
Integrator "bdpt" "integer maxdepth" [ 12 ]
WorldBegin
"""

FLOOR = """AttributeBegin
  # A glossy floor (pbrt-v3's uber, roughness remapped), as under pbrt-v3's glass vessel.
  Material "uber" "rgb Kd" [ 0.64 0.64 0.64 ] "rgb Ks" [ 0.1 0.1 0.1 ] "float roughness" [ 0.0104 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -6 -6 0 6 -6 0 6 6 0 -6 6 0 ]
AttributeEnd
"""

GLASS = """AttributeBegin
  Material "glass" "float index" [ 1.5 ]
  Translate -0.55 0.1 0.45
  Shape "sphere" "float radius" [ 0.45 ]
AttributeEnd
AttributeBegin
  Material "glass" "float index" [ 1.25 ]
  {prism}
AttributeEnd
""".format(prism=prism(0.6, 0.35, 0.32, 0.8, 12))

SKY = 'LightSource "infinite" "rgb L" [ 0.02 0.02 0.025 ]\n'
CAM = "0.3 -3.6 2.4  0.05 0.2 0.3  0 0 1"

def write(name, title, what, lights, extra="", cam=CAM, fov=34):
    text = HEADER.format(title=title, what=what.replace("\n", "\n# "), cam=cam, fov=fov, name=name)
    text += SKY + lights + FLOOR + GLASS + extra + "WorldEnd\n"
    with open(os.path.join(HERE, name + ".pbrt"), "w") as f:
        f.write(text)

write("spot", "(a) Caustics from a spot light through closed glass solids.",
      "A glass sphere (index 1.5) and a faceted 12-sided glass prism (index 1.25) on a glossy floor,\n"
      "lit by a spot light and a dim constant sky. The caustics L S S D E come from a delta light:\n"
      "BDPT makes them only by light tracing (t = 1), and the bidirectional mutation only by\n"
      "regenerating the whole light side and joining it to the lens.",
      'AttributeBegin\n  LightSource "spot" "point from" [ 1.2 1.6 3.4 ] "point to" [ 0 0.2 0.3 ]'
      ' "float coneangle" [ 28 ] "float conedelta" [ 6 ] "rgb I" [ 30 30 30 ]\nAttributeEnd\n')

write("point", "(b) Caustics from a point light through closed glass solids.",
      "Scene (a) with the spot light replaced by a point light at its position: the same\n"
      "L S S D E caustics, from a light that emits in every direction (most light paths miss the glass).",
      'AttributeBegin\n  LightSource "point" "point from" [ 1.2 1.6 3.4 ] "rgb I" [ 30 30 30 ]\nAttributeEnd\n')

write("tiny-area", "(c) Caustics from a tiny, very bright area light.",
      "Scene (a) lit by a sphere light of radius 2 mm (scene units are decimetres) instead of the spot: the caustics can be\n"
      "made by several strategies, but the paths that hit the light from the eye side (s = 0) are\n"
      "very rare and very bright, and the glass's internal reflections make sharp, bright paths.",
      'AttributeBegin\n  AreaLightSource "diffuse" "rgb L" [ 16000 16000 16000 ]\n  Material "matte" "rgb Kd" [ 0 0 0 ]\n'
      '  Translate 1.2 1.6 3.4\n  Shape "sphere" "float radius" [ 0.02 ]\nAttributeEnd\n')

MIRROR = """AttributeBegin
  # A vertical mirror behind the glass: the camera sees the floor's caustics in it.
  Material "mirror" "rgb Kr" [ 0.9 0.9 0.9 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -2.2 1.6 0 2.2 1.6 0 2.2 1.6 2.0 -2.2 1.6 2.0 ]
AttributeEnd
"""

write("mirrored", "(d) A caustic seen in a mirror: paths L S+ D S+ E.",
      "Scene (c)'s tiny sphere light and glass solids, with a mirror standing behind them, facing\n"
      "the camera. The caustics seen in the mirror are paths L S S D S E: no BDPT connection can\n"
      "make them but the eye subpath hitting the 4 mm wide light (s = 0); Metropolis and photon methods\n"
      "find them well.",
      'AttributeBegin\n  AreaLightSource "diffuse" "rgb L" [ 16000 16000 16000 ]\n  Material "matte" "rgb Kd" [ 0 0 0 ]\n'
      '  Translate 1.0 -0.6 3.0\n  Shape "sphere" "float radius" [ 0.02 ]\nAttributeEnd\n',
      extra=MIRROR, cam="0.2 -3.8 1.6  0.0 1.0 0.5  0 0 1", fov=40)

write("lamp", "(e) A point light inside a glass ball: every light path leaves through the glass.",
      "Scene (b)'s point light moved to the centre of the glass sphere (index 1.5) that stands on the\n"
      "floor, as a bulb in a glass lamp: nothing is lit by it directly, and its light is all caustics\n"
      "(L S D E and longer) and their reflections. BDPT makes them by light tracing (t = 1) and by\n"
      "connections from light subpaths that have left the glass; the bidirectional mutation only\n"
      "by regenerating the light side past the glass, and the caustic perturbation moves them.",
      'AttributeBegin\n  LightSource "point" "point from" [ -0.55 0.1 0.45 ] "rgb I" [ 3 3 3 ]\nAttributeEnd\n')

write("sun", "(f) Caustics from the sun: a distant light through closed glass solids.",
      "Scene (a) lit by a distant light (a sun, from high on the right) instead of the spot. A distant\n"
      "light's x0 is a direction, fixed like a point light's position: its caustics L S S D E, as\n"
      "from a point light, are made by BDPT only by light tracing (t = 1), and the shadows are sharp.",
      'AttributeBegin\n  LightSource "distant" "point from" [ 1.2 1.6 3.4 ] "point to" [ 0 0.2 0.3 ] "rgb L" [ 3 3 3 ]\nAttributeEnd\n')
