// Pre-notched strip for crack_speed.toml: 0.2 x 0.08 x 0.016 m (x, y, z), a V notch cut from the
// edge x = 0 at mid-height through the whole thickness: depth 0.03 m (tip at x = 0.03, y = 0.04),
// opening 0.006 m at the edge. Pulled along y, the crack runs from the tip along y = 0.04.
// Physical groups: ymin, ymax (grip faces), notch (its two flanks), body. Uniform size (the scene's h).
SetFactory("OpenCASCADE");
L = 0.2; H = 0.08; T = 0.016;   // length, height, thickness [m]
d = 0.03; w = 0.006;            // notch depth and opening [m]
o = 0.002;                      // overshoot so the cut leaves no sliver faces
Box(1) = {0, 0, 0, L, H, T};
hw = 0.5 * w * (d + o) / d;     // half opening at x = -o on the same V
Point(101) = {-o, H/2 - hw, -o};
Point(102) = {-o, H/2 + hw, -o};
Point(103) = {d, H/2, -o};
Line(101) = {101, 102};
Line(102) = {102, 103};
Line(103) = {103, 101};
Curve Loop(101) = {101, 102, 103};
Plane Surface(101) = {101};
wedge[] = Extrude {0, 0, T + 2*o} { Surface{101}; };
BooleanDifference{ Volume{1}; Delete; }{ Volume{wedge[1]}; Delete; }
e = 1e-6;
Physical Surface("ymin") = Surface In BoundingBox{-e, -e, -e, L+e, e, T+e};
Physical Surface("ymax") = Surface In BoundingBox{-e, H-e, -e, L+e, H+e, T+e};
Physical Surface("notch") = Surface In BoundingBox{-e, H/2 - w/2 - e, -e, d + e, H/2 + w/2 + e, T + e};
Physical Volume("body") = Volume{:};
