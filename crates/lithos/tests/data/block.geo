// A 0.1 m cube meshed with tetrahedra, with named faces.
// gmsh block.geo -3 -format msh41 -o block_t4.msh
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 0.1, 0.1, 0.1};
Mesh.MeshSizeMax = 0.04;
Physical Surface("xmin") = {1};
Physical Surface("xmax") = {2};
Physical Volume("block") = {1};
