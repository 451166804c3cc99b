// A 0.2 m x 0.1 m plate, structured 8 x 4 quadrangles, with named edges.
// gmsh plate.geo -2 -format msh41 -o plate_q4.msh          (ASCII)
// gmsh plate.geo -2 -format msh41 -bin -o plate_q4_bin.msh (binary)
Point(1) = {0, 0, 0};
Point(2) = {0.2, 0, 0};
Point(3) = {0.2, 0.1, 0};
Point(4) = {0, 0.1, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = 9;
Transfinite Curve{2, 4} = 5;
Transfinite Surface{1};
Recombine Surface{1};
Physical Curve("bottom") = {1};
Physical Curve("right") = {2};
Physical Curve("top") = {3};
Physical Curve("left") = {4};
Physical Surface("plate") = {1};
