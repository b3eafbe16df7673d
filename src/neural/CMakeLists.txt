# Networks exported to ONNX and run through the ONNX Runtime C API (its header stays in
# onnx_model.cpp), latent vectors (.npy, EXR), and the Shapley analysis of latent spaces.
add_library(knit_neural STATIC onnx_model.cpp latents.cpp shapley.cpp neural_btf.cpp)
target_link_libraries(knit_neural PUBLIC knit_core PRIVATE onnxruntime::onnxruntime OpenImageIO::OpenImageIO TBB::tbb)
