"""Graph-conv exactness, fixed-matrix bicubic, model shapes (run: /usr/bin/python3 -m unittest discover -s training/tests)."""
import unittest

import torch
import torch.nn.functional as F

from training.urgr_train.models import (BicubicResize, GraphAggregate, GraphConv, GViT, HQNet,
                               bicubic_matrix, build_classifier, dense_normalised_adjacency, exported_form)


class GraphConvTest(unittest.TestCase):
    def test_fast_aggregation_equals_dense_normalised_adjacency(self):
        torch.manual_seed(1)
        h, w, c = 5, 7, 3
        features = torch.randn(1, c, h, w, dtype=torch.float64)
        aggregate = GraphAggregate(c).double()
        adjacency = dense_normalised_adjacency(h, w)
        nodes = features[0].reshape(c, h * w).T          # [N, C], row-major pixel order
        dense = (adjacency @ nodes).T.reshape(1, c, h, w)
        # Both the training (box-sum) form and the exported (fixed depthwise conv) form.
        self.assertLess((aggregate(features) - dense).abs().max().item(), 1e-12)
        with exported_form():
            self.assertLess((aggregate(features) - dense).abs().max().item(), 1e-12)

    def test_self_loop_aggregation_equals_dense_adjacency_with_identity(self):
        torch.manual_seed(3)
        h, w, c = 5, 6, 2
        features = torch.randn(1, c, h, w, dtype=torch.float64)
        aggregate = GraphAggregate(c, self_loops=True).double()
        adjacency = dense_normalised_adjacency(h, w, self_loops=True)
        self.assertAlmostEqual(adjacency[0, 0].item(), 1 / 4, places=12)  # a corner: itself + 3 neighbours
        nodes = features[0].reshape(c, h * w).T
        dense = (adjacency @ nodes).T.reshape(1, c, h, w)
        self.assertLess((aggregate(features) - dense).abs().max().item(), 1e-12)
        with exported_form():
            self.assertLess((aggregate(features) - dense).abs().max().item(), 1e-12)
        self.assertGreater((GraphAggregate(c).double()(features) - dense).abs().max().item(), 1e-3)

    def test_dense_adjacency_degrees_at_border(self):
        e = dense_normalised_adjacency(3, 3)
        # The centre of a 3x3 image has 8 neighbours, each corner has 3: weight 1/sqrt(8*3).
        self.assertAlmostEqual(e[4, 0].item(), (8 * 3) ** -0.5, places=12)
        self.assertEqual(e[0, 0].item(), 0.0)  # no self loop

    def test_graph_conv_equals_dense_formula(self):
        torch.manual_seed(2)
        h, w, c_in, c_out = 4, 6, 3, 5
        layer = GraphConv(c_in, c_out).double()
        x = torch.randn(2, c_in, h, w, dtype=torch.float64)
        adjacency = dense_normalised_adjacency(h, w)
        weight = layer.weight.weight[:, :, 0, 0]         # [2*c_out, c_in]
        bias = layer.weight.bias
        for b in range(2):
            nodes = x[b].reshape(c_in, h * w).T
            pre = adjacency @ nodes @ weight.T + bias     # D^-1/2 E D^-1/2 H W
            expected = F.glu(pre, dim=1).T.reshape(c_out, h, w)
            self.assertLess((layer(x)[b] - expected).abs().max().item(), 1e-12)


class BicubicTest(unittest.TestCase):
    def test_matrix_resize_equals_torch_bicubic(self):
        torch.manual_seed(3)
        x = torch.randn(1, 2, 6, 9, dtype=torch.float64)
        for (ho, wo) in [(12, 18), (5, 4), (6, 9)]:
            resize = BicubicResize(6, 9, ho, wo).double()
            resize.mw_t = torch.tensor(bicubic_matrix(9, wo).T)
            resize.mh_t = torch.tensor(bicubic_matrix(6, ho).T)
            expected = F.interpolate(x, size=(ho, wo), mode="bicubic", align_corners=False)
            self.assertLess((resize(x) - expected).abs().max().item(), 1e-10, f"size {ho}x{wo}")

    def test_rows_sum_to_one(self):
        m = bicubic_matrix(7, 15)
        self.assertTrue(abs(m.sum(1) - 1.0).max() < 1e-12)


class ModelShapeTest(unittest.TestCase):
    def test_classifiers_give_six_logits(self):
        x = torch.randn(2, 3, 32, 32)
        for name, config in [("gvit", dict(patch=8, dim=16, depth=1, heads=2, gcn_channels=(4, 8))),
                             ("vit", dict(patch=8, dim=16, depth=1, heads=2)),
                             ("gcn", dict(gcn_stage_channels=(4, 8))), ("cnn", dict(cnn_channels=(4, 4, 8, 8, 8))),
                             ("densenet", dict(growth_rate=4, block_config=(1, 1), num_init_features=8))]:
            model = build_classifier(name, image_size=32, **config).eval()
            self.assertEqual(tuple(model(x).shape), (2, 6), name)

    def test_hqnet_keeps_size(self):
        model = HQNet(image_size=32, width=4, edge_width=4, latent=(4, 4, 8)).eval()
        out = model(torch.randn(2, 3, 32, 32), torch.zeros(2, 1, 32, 32))
        self.assertEqual(tuple(out.shape), (2, 3, 32, 32))

    def test_bad_sizes_are_rejected(self):
        with self.assertRaises(ValueError):
            GViT(image_size=30, patch=8)
        with self.assertRaises(ValueError):
            HQNet(image_size=36)
        with self.assertRaises(ValueError):
            build_classifier("resnet1000")


if __name__ == "__main__":
    unittest.main()
