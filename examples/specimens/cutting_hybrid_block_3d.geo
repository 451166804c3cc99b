// the hybrid 3D cut's elements: gmsh cutting_hybrid_block_3d.geo -3 -format msh41 -o cutting_hybrid_block_3d.msh
Point(1) = {0, 0.001, 0}; Point(2) = {0.019, 0.001, 0};
Point(3) = {0.019, 0.012, 0}; Point(4) = {0, 0.012, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
Field[1] = MathEval; Field[1].F = "min(0.004, 0.001 + 0.25*(0.012 - y))";
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0; Mesh.MeshSizeFromPoints = 0; Mesh.MeshSizeFromCurvature = 0;
Mesh.Algorithm = 6; Recombine Surface{1}; Mesh.RecombinationAlgorithm = 1;
s[] = Extrude {0, 0, 0.008} { Surface{1}; Layers{8}; Recombine; };
Physical Surface("bottom") = {s[2]}; Physical Surface("right") = {s[3]};
Physical Surface("top") = {s[4]}; Physical Surface("left") = {s[5]}; Physical Volume("block") = {s[1]};
