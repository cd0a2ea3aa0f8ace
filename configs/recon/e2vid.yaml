# E2VID recurrent UNet (Rebecq et al., TPAMI 2019): the paper's size, about 10.7M parameters.
# Four scales (full, 1/2, 1/4, 1/8): a head and three recurrent encoders.
arch: e2vid
num_bins: 5
base_channels: 32
num_encoders: 3
num_residual_blocks: 2
kernel_size: 5
recurrent: convlstm
recurrent_kernel_size: 3
