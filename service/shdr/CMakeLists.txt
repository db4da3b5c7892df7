# The MTConnect SHDR adapter (docs/guides/mtconnect.md): a TCP server agents connect to.
toolpose_sink(shdr SOURCES src/shdr.cpp)
