// The translation unit that builds the programs' and benchmarks' shared precompiled header
// (tools/CMakeLists.txt, SQGRASP_TOOLS_PCH); it has no code of its own.
