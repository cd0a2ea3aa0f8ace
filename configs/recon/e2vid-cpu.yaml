# A smaller E2VID for CPU training and inference: base 16 channels, about 2.7M parameters,
# about a quarter of the paper model's multiply-adds. Same four scales.
arch: e2vid
num_bins: 5
base_channels: 16
num_encoders: 3
num_residual_blocks: 2
kernel_size: 5
recurrent: convlstm
recurrent_kernel_size: 3
