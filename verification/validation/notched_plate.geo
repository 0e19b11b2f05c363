// Single-edge-notched plate (SENT) for the mode-I convergence study and the LEFM benchmark
// (docs/method.md §16; verification/studies/notched_plate.py):
//   0.24 x 0.1 x 0.04 m (x: length between the grips, y: width W, z: thickness B),
//   a straight slot of width w cut a = 0.05 m deep from the long edge y = W at mid-length x = L/2,
//   through the whole thickness, with a flat root at y = W - a (ligament (W - a) B = 2e-3 m^2).
// Physical groups: xmin, xmax (grip faces), notch (the slot's three faces), body.
// Element size: uniform h from `ductile mesh geo ... --h H` (MeshSizeMax = h, MeshSizeMin = h/2); no size
// field: the cohesive zone of the study (about 55 mm) spans 3 elements at h = 18 mm, 8 at 7 mm. gmsh
// grades the mesh down to about w at the slot's root by itself (its faces are w wide).
// Mesh with:  ductile mesh geo meshes/notched_plate.geo --h 0.01 -o notched_plate_h10.msh
SetFactory("OpenCASCADE");
L = 0.24; W = 0.1; B = 0.04;   // length, width, thickness [m]
a = 0.05;                      // notch depth [m]
w = 0.002;                     // slot width [m]: w / a = 0.04, a sharp crack for LEFM
o = 0.01;                      // overshoot so the cut leaves no sliver faces
Box(1) = {0, 0, 0, L, W, B};
Box(2) = {L/2 - w/2, W - a, -o, w, a + o, B + 2*o};
BooleanDifference{ Volume{1}; Delete; }{ Volume{2}; Delete; }
e = 1e-6;
Physical Surface("xmin") = Surface In BoundingBox{-e, -e, -e, e, W+e, B+e};
Physical Surface("xmax") = Surface In BoundingBox{L-e, -e, -e, L+e, W+e, B+e};
Physical Surface("notch") = Surface In BoundingBox{L/2 - w/2 - e, W - a - e, -e, L/2 + w/2 + e, W + e, B + e};
Physical Volume("body") = Volume{:};
