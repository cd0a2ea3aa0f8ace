# FireNet (Scheerlinck et al., WACV 2020): 16 channels at full resolution, 37,777 parameters.
arch: firenet
num_bins: 5
base_channels: 16
kernel_size: 3
recurrent_kernel_size: 3
