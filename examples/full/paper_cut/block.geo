// The paper-size block of the hybrid cut (examples/full/paper_cut_hybrid_2d.toml): 1.0 x 0.526 m
// (the area of 92,000 discs of radii 1-1.5 mm at porosity 0.13), the rock surface at y = 0,
// less the particle zone's core [0, 0.30] x [-0.10, 0]: an L-shaped mesh of Q4 whose inner
// corner edges lie inside the particle region (the overlap, 20 mm wide). Elements of 5 mm at
// the overlap, growing with the distance to 60 mm.
//   gmsh block.geo -2 -format msh41 -o block.msh
L = 1.0; H = 0.526; a = 0.30; b = 0.10;
Point(1) = {a, 0, 0}; Point(2) = {L, 0, 0}; Point(3) = {L, -H, 0};
Point(4) = {0, -H, 0}; Point(5) = {0, -b, 0}; Point(6) = {a, -b, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 5}; Line(5) = {5, 6}; Line(6) = {6, 1};
Curve Loop(1) = {1, 2, 3, 4, 5, 6}; Plane Surface(1) = {1};
Field[1] = Distance; Field[1].CurvesList = {5, 6}; Field[1].NumPointsPerCurve = 200;
Field[2] = Threshold; Field[2].InField = 1; Field[2].SizeMin = 0.005; Field[2].SizeMax = 0.06;
Field[2].DistMin = 0.03; Field[2].DistMax = 0.4;
Background Field = 2;
Mesh.MeshSizeExtendFromBoundary = 0; Mesh.MeshSizeFromPoints = 0; Mesh.MeshSizeFromCurvature = 0;
Mesh.Algorithm = 6; Recombine Surface{1}; Mesh.RecombinationAlgorithm = 1;
Physical Curve("top") = {1}; Physical Curve("right") = {2}; Physical Curve("bottom") = {3};
Physical Curve("left") = {4}; Physical Curve("inner") = {5, 6}; Physical Surface("block") = {1};
